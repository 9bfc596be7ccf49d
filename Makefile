# ctd - build, test and install.  Plain GNU make; honours CC, CFLAGS,
# LDFLAGS, PREFIX and DESTDIR.  `make help` lists the targets.

CC      ?= cc
CXX     ?= c++
PYTHON  ?= /usr/bin/python3
PREFIX  ?= /usr/local
DESTDIR ?=
LIBDIR  ?= $(PREFIX)/lib
INCDIR  ?= $(PREFIX)/include
BINDIR  ?= $(PREFIX)/bin
MANDIR  ?= $(PREFIX)/share/man

WARN    = -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
          -Wvla -Wpointer-arith -Wcast-qual -Wwrite-strings -Wundef \
          -Wformat=2 -Wconversion -Wno-sign-conversion -Werror=implicit-function-declaration
CFLAGS  ?= -O2 -g
CPPFLAGS ?=
# CTD_EXPERIMENTAL: ctd's own sources see the generation API of ctd.h.
ALL_CFLAGS = -std=c99 -pedantic $(WARN) -fPIC -D_POSIX_C_SOURCE=200809L -DCTD_EXPERIMENTAL -Isrc \
             $(CPPFLAGS) $(CFLAGS)
LDLIBS_CORE = -lm -lpthread

# The exporters' libraries: flags from pkg-config where it knows them,
# else Debian's paths; without the library (no pkg-config entry and no
# header) ctdgen is built without that export format and says so when
# asked for it.  Override any of these on the command line.
PKG_CONFIG ?= pkg-config
ifeq ($(origin HAVE_EXR),undefined)
HAVE_EXR := $(shell $(PKG_CONFIG) --exists OpenEXR 2>/dev/null && echo 1 || \
              { test -f /usr/include/OpenEXR/openexr.h && echo 1 || echo 0; })
endif
ifeq ($(origin HAVE_HDF5),undefined)
HAVE_HDF5 := $(shell $(PKG_CONFIG) --exists hdf5 2>/dev/null && echo 1 || \
               { test -f /usr/include/hdf5/serial/hdf5.h && echo 1 || echo 0; })
endif
ifeq ($(HAVE_EXR),1)
ifeq ($(origin EXR_CFLAGS),undefined)
EXR_CFLAGS := $(shell $(PKG_CONFIG) --cflags OpenEXR 2>/dev/null || echo -I/usr/include/OpenEXR)
endif
ifeq ($(origin EXR_LIBS),undefined)
EXR_LIBS := $(shell $(PKG_CONFIG) --libs-only-L OpenEXR 2>/dev/null) -lOpenEXRCore
endif
else
EXR_CFLAGS = -DCTD_NO_OPENEXR
EXR_LIBS   =
endif
ifeq ($(HAVE_HDF5),1)
ifeq ($(origin HDF5_CFLAGS),undefined)
HDF5_CFLAGS := $(shell $(PKG_CONFIG) --cflags hdf5 2>/dev/null || echo -I/usr/include/hdf5/serial)
endif
ifeq ($(origin HDF5_LIBS),undefined)
HDF5_LIBS := $(shell $(PKG_CONFIG) --exists hdf5 2>/dev/null && \
               echo "`$(PKG_CONFIG) --libs hdf5` -lhdf5_hl" || echo -lhdf5_serial -lhdf5_serial_hl)
endif
else
HDF5_CFLAGS = -DCTD_NO_HDF5
HDF5_LIBS   =
endif
CLI_CFLAGS  = $(EXR_CFLAGS) $(HDF5_CFLAGS)
CLI_LIBS    = $(EXR_LIBS) $(HDF5_LIBS)

B = build
# The layers of docs/architecture.md, bottom up.  libctd holds the first
# four; the exporters and the command line are linked into ctdgen only.
LAYERS   = runtime numerics physics generators
LIB_SRC  = $(foreach l,$(LAYERS),$(wildcard src/$(l)/*.c))
LIB_OBJ  = $(LIB_SRC:src/%.c=$(B)/obj/%.o)
LIB_HDR  = src/ctd.h $(foreach l,$(LAYERS),$(wildcard src/$(l)/*.h))
CLI_SRC  = $(wildcard src/exporters/*.c) $(filter-out src/cli/ctdgen.c,$(wildcard src/cli/*.c))
CLI_OBJ  = $(CLI_SRC:src/%.c=$(B)/obj/%.o)
CLI_HDR  = src/ctd.h src/exporters/export.h src/cli/cli.h
TEST_SRC = $(wildcard tests/test_*.c)
TEST_BIN = $(TEST_SRC:tests/%.c=$(B)/tests/%)
BENCH_SRC = $(wildcard bench/*.c)
BENCH_BIN = $(BENCH_SRC:bench/%.c=$(B)/bench/%)

.PHONY: golden all deps test test-c test-python test-cxx test-mitsuba asan fuzz fuzz-run tables \
        install uninstall clean bench help

all: $(B)/libctd.a $(B)/libctd.so $(B)/ctdgen

help:
	@echo "make              build build/libctd.a, build/libctd.so, build/ctdgen (= make all)"
	@echo "make deps         install missing Debian packages where apt-get and root/sudo exist;"
	@echo "                  elsewhere list what is missing and go on"
	@echo "make tables       build and generate the default table set into tables/"
	@echo "make test         make deps, then every C, C++ and Python test"
	@echo "make test-c       the layer check, the cmocka tests and the hostile-file replay"
	@echo "make test-cxx     the public header as C++, the C examples of the README and"
	@echo "                  docs/examples, and the runtime-only link check"
	@echo "make test-python  the pytest tests (with $(PYTHON))"
	@echo "make asan         the C tests under AddressSanitizer + UBSan (clang)"
	@echo "make fuzz         build the libFuzzer loader target (clang)"
	@echo "make fuzz-run     run it (FUZZ_SECONDS, default 300)"
	@echo "make golden       regenerate tests/golden, tests/hostile and tests/fuzz-corpus"
	@echo "make bench        run the benchmarks (bench/)"
	@echo "make install      install ctd.h, libctd.a/.so, ctdgen, ctdgen.1 and ctd.pc"
	@echo "                  (PREFIX, DESTDIR, LIBDIR, INCDIR, BINDIR, MANDIR)"
	@echo "make uninstall    remove what install installed"
	@echo "make clean        remove build/ and build-asan/"
	@echo "Variables: CC CXX CFLAGS CPPFLAGS LDFLAGS PYTHON PKG_CONFIG; HAVE_EXR=0 or"
	@echo "HAVE_HDF5=0 build ctdgen without that export format (found by pkg-config)."

deps:
	@sh tools/deps.sh
	-@sh tools/mitsuba-venv.sh $(B)/venv

$(B)/obj/cli/%.o: src/cli/%.c $(CLI_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(CLI_CFLAGS) -c $< -o $@

$(B)/obj/exporters/%.o: src/exporters/%.c $(CLI_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(CLI_CFLAGS) -c $< -o $@

# Library objects hide everything but the CTD_API functions of ctd.h.
$(B)/obj/%.o: src/%.c $(LIB_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -fvisibility=hidden -c $< -o $@

$(B)/libctd.a: $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

$(B)/libctd.so: $(LIB_OBJ)
	$(CC) -shared -Wl,-soname,libctd.so.0 $(LDFLAGS) -o $@ $^ $(LDLIBS_CORE)
	ln -sf libctd.so $(B)/libctd.so.0

$(B)/ctdgen: $(B)/obj/cli/ctdgen.o $(CLI_OBJ) $(B)/libctd.a
	$(CC) $(LDFLAGS) -o $@ $^ $(CLI_LIBS) $(LDLIBS_CORE)

# --- tests -----------------------------------------------------------
$(B)/tests/%: tests/%.c tests/ctd_test.h $(B)/libctd.a $(CLI_OBJ)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) $(CLI_CFLAGS) -Itests -o $@ $< $(CLI_OBJ) $(B)/libctd.a \
	    $(LDFLAGS) -lcmocka $(CLI_LIBS) $(LDLIBS_CORE)

# The generated table sets of test_brdf_lanes and test_sample_lanes
# (tests/fixtures/lanes_tables.h), made once per build of the library
# instead of in every binary's set-up; the binaries read them from beside
# themselves, and generate a set themselves when its file is absent.
LANES_TABLES = $(B)/tests/lanes-linear.ctd $(B)/tests/lanes-cubic.ctd
$(B)/tests/make_lanes_tables: tests/fixtures/make_lanes_tables.c tests/fixtures/lanes_tables.h \
                              tests/ctd_test.h $(B)/libctd.a
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -Itests -o $@ $< $(B)/libctd.a $(LDFLAGS) -lcmocka $(LDLIBS_CORE)
$(B)/tests/lanes-%.ctd: $(B)/tests/make_lanes_tables
	$(B)/tests/make_lanes_tables $* $@
$(B)/tests/test_brdf_lanes $(B)/tests/test_sample_lanes: tests/fixtures/lanes_tables.h

# The public header must compile as C++ too, with and without the
# experimental part.
$(B)/tests/cxx_header: tests/cxx_header.cpp src/ctd.h $(B)/libctd.a
	@mkdir -p $(dir $@)
	$(CXX) -std=c++11 -Wall -Wextra -pedantic -Werror -Isrc -DCTD_EXPERIMENTAL -fsyntax-only $<
	$(CXX) -std=c++11 -Wall -Wextra -pedantic -Werror -Isrc -o $@ $< $(B)/libctd.a $(LDLIBS_CORE)

test-cxx: $(B)/tests/cxx_header $(B)/examples/brdf_plan $(B)/libctd.a
	$(B)/tests/cxx_header
	$(B)/examples/brdf_plan tables/ctd-default.ctd
	sh tests/link/check-engine.sh "$(CC)" $(B)/libctd.a $(B)/examples/engine
	$(B)/examples/engine tables/ctd-default.ctd

# The C example of the README and docs/examples: built with the public
# header only, the way a renderer links it.
$(B)/examples/brdf_plan: docs/examples/brdf_plan.c src/ctd.h $(B)/libctd.a
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -o $@ $< $(B)/libctd.a $(LDLIBS_CORE)

test-c: all $(TEST_BIN) $(LANES_TABLES) $(B)/fuzz_replay
	@fail=""; echo "== tests/link/check-layers.sh"; sh tests/link/check-layers.sh $(B) || fail="check-layers"; \
	    for t in $(TEST_BIN); do echo "== $$t"; $$t || fail="$$fail $$(basename $$t)"; done; \
	    echo "== $(B)/fuzz_replay"; $(B)/fuzz_replay tests/hostile tests/golden tests/fuzz-corpus || fail="$$fail fuzz_replay"; \
	    if [ -n "$$fail" ]; then echo "C tests FAILED:$$fail"; exit 1; fi; echo "C tests: all passed"

test-python: $(B)/libctd.so $(B)/ctdgen
	CTD_LIB=$(CURDIR)/$(B)/libctd.so CTDGEN=$(CURDIR)/$(B)/ctdgen \
	    PYTHONPATH=$(CURDIR)/bindings/python $(PYTHON) -m pytest -q tests/python

# Mitsuba 3 renders with the ctd BSDF (tests/mitsuba), in the venv of
# tools/mitsuba-venv.sh (mitsuba pinned there); skipped, with a message,
# only when that venv cannot be made (exit 3: no network or no venv module).
test-mitsuba: $(B)/libctd.so
	@sh tools/mitsuba-venv.sh $(B)/venv; rc=$$?; \
	if [ $$rc -eq 3 ]; then echo "test-mitsuba: SKIPPED: Mitsuba could not be installed (see above)"; exit 0; fi; \
	[ $$rc -eq 0 ] || exit $$rc; \
	CTD_LIB=$(CURDIR)/$(B)/libctd.so PYTHONPATH=$(CURDIR)/bindings/python \
	    $(B)/venv/bin/python -m pytest -q -p no:cacheprovider tests/mitsuba

test: deps
	@rc=0; $(MAKE) test-c test-cxx || rc=1; $(MAKE) test-python || rc=1; \
	    $(MAKE) test-mitsuba || rc=1; exit $$rc

# --- fuzzing -----------------------------------------------------------
$(B)/fuzz_replay: tests/fuzz/fuzz_load.c tests/fuzz/replay.c $(B)/libctd.a
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -o $@ tests/fuzz/fuzz_load.c tests/fuzz/replay.c $(B)/libctd.a $(LDLIBS_CORE)

FUZZ_CFLAGS = -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
fuzz:
	@mkdir -p $(B)/fuzz
	clang -std=c99 -Isrc -D_POSIX_C_SOURCE=200809L -DCTD_EXPERIMENTAL $(FUZZ_CFLAGS) -o $(B)/fuzz/fuzz_load \
	    tests/fuzz/fuzz_load.c $(LIB_SRC) $(LDLIBS_CORE)
	@echo "run: $(B)/fuzz/fuzz_load -max_total_time=600 tests/fuzz-corpus"

fuzz-run: fuzz
	mkdir -p $(B)/fuzz/corpus
	$(B)/fuzz/fuzz_load -max_total_time=$${FUZZ_SECONDS:-300} -max_len=8192 -print_final_stats=1 \
	    $(B)/fuzz/corpus tests/fuzz-corpus tests/golden tests/hostile

# Regenerates the golden, hostile and seed files after a format change.
$(B)/make_golden: tests/tools/make_golden.c $(B)/libctd.a
	$(CC) $(ALL_CFLAGS) -o $@ $< $(B)/libctd.a $(LDLIBS_CORE)

golden: $(B)/make_golden
	$(B)/make_golden tests/golden/v1.0-small.ctd
	$(PYTHON) tests/tools/make_hostile.py
	$(PYTHON) tests/tools/make_corpus.py

# --- sanitizers --------------------------------------------------------
asan:
	$(MAKE) B=build-asan CC=clang \
	    CFLAGS="-O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" \
	    LDFLAGS="-fsanitize=address,undefined" test-c

# --- tables --------------------------------------------------------------
tables: deps all
	sh tables/make-tables.sh $(B)/ctdgen

# --- benchmarks ------------------------------------------------------------
$(B)/bench/%: bench/%.c bench/bench_util.h $(B)/libctd.a
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -Ibench -o $@ $< $(B)/libctd.a $(LDFLAGS) $(LDLIBS_CORE)

bench: all $(BENCH_BIN)
	sh bench/run.sh

# --- install -----------------------------------------------------------------
install: all
	install -d $(DESTDIR)$(INCDIR) $(DESTDIR)$(LIBDIR)/pkgconfig $(DESTDIR)$(BINDIR) \
	    $(DESTDIR)$(MANDIR)/man1
	install -m 644 src/ctd.h $(DESTDIR)$(INCDIR)/ctd.h
	install -m 644 $(B)/libctd.a $(DESTDIR)$(LIBDIR)/libctd.a
	install -m 755 $(B)/libctd.so $(DESTDIR)$(LIBDIR)/libctd.so.0
	ln -sf libctd.so.0 $(DESTDIR)$(LIBDIR)/libctd.so
	install -m 755 $(B)/ctdgen $(DESTDIR)$(BINDIR)/ctdgen
	install -m 644 docs/ctdgen.1 $(DESTDIR)$(MANDIR)/man1/ctdgen.1
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$(LIBDIR)|' -e 's|@INCDIR@|$(INCDIR)|' \
	    -e 's|@VERSION@|$(shell sed -n 's/^#define CTD_VERSION_STRING "\(.*\)"/\1/p' src/ctd.h)|' \
	    ctd.pc.in > $(DESTDIR)$(LIBDIR)/pkgconfig/ctd.pc

uninstall:
	rm -f $(DESTDIR)$(INCDIR)/ctd.h $(DESTDIR)$(LIBDIR)/libctd.a $(DESTDIR)$(LIBDIR)/libctd.so* \
	    $(DESTDIR)$(BINDIR)/ctdgen $(DESTDIR)$(LIBDIR)/pkgconfig/ctd.pc \
	    $(DESTDIR)$(MANDIR)/man1/ctdgen.1

clean:
	rm -rf build build-asan
