/*
 * ctdgen.c - main() of the ctdgen command line tool (docs/ctdgen.md,
 * docs/ctdgen.1).
 *
 * Owns option parsing, the mapping of options onto ctd_gen_opts (range,
 * method, dtype, threads, tol, certificate points, per-axis overrides, the
 * recorded command),
 * the progress bar, --dry-run, the scene-driven selection of tables and
 * ranges, and writing the result as a ctd file or an export.  Exit status:
 * 0 success, 1 failure (I/O, generation, bad input file, bad scene file),
 * 2 usage error (one line on stderr).
 */
#include "cli/cli.h"

#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define MAX_AXIS_OPTS 64
#define MAX_METHOD_OPTS 8

enum fmt { FMT_CTD, FMT_EXR, FMT_HDF5, FMT_HEADER };
static const char *const fmt_names[] = {"ctd", "exr", "hdf5", "header"};
static const char *const fmt_ext[] = {"ctd", "exr", "h5", "h"};

/* The tables, their axes and their methods are the library's
 * (ctd_gen_tables, ctd_gen_axes, ctd_gen_methods), so that a misspelt
 * --axis or --method is rejected before any work is done.  Table ti is
 * TABLE_ID(ti): g1, renorm, conv, lobe, the order of want[] and of the scene's
 * needs. */
#define N_TABLES 4
#define TABLE_ID(ti) (ctd_gen_tables()[ti])

typedef struct options {
    int want[N_TABLES];
    const char *range;
    const char *output;
    ctdcli_axis_opt axis[MAX_AXIS_OPTS];
    size_t n_axis;
    struct { char table[16]; const char *name; } method[MAX_METHOD_OPTS];
    size_t n_method;
    double tol;
    size_t cert_points; /* 0 = each table's preset */
    int dtype; /* 0 = per format default */
    int threads;
    int dry_run, quiet;
    const char *info, *cmp_a, *cmp_b, *scene, *input;
    int format;
    int have_table, have_range;
} options;

static const char *progname = "ctdgen";

static int usage_error(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;
static int usage_error(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "%s: ", progname);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, " (try '%s --help')\n", progname);
    return CTDCLI_EXIT_USAGE;
}

static int failure(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;
static int failure(const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "%s: ", progname);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return CTDCLI_EXIT_FAIL;
}

static void print_help(void)
{
    printf(
        "Usage: ctdgen --table {g1,renorm,conv,lobe,all}[,...] [options]   generate tables\n"
        "       ctdgen --scene FILE [options]      generate what a scene's materials need\n"
        "       ctdgen --input FILE --format F     convert a ctd file to an export format\n"
        "       ctdgen --info FILE                 describe a ctd file\n"
        "       ctdgen --compare A B               differences between two ctd files\n"
        "\n"
        "Generation:\n"
        "  --table T          g1, renorm, conv, lobe, all, or a comma list (g1,conv)\n"
        "  --range R          hp17, default or compact (default: default)\n"
        "  --axis SPEC        per-axis override [TABLE.]AXIS:key=val[,key=val...]\n"
        "                     keys lo, hi (numbers or inf), n (node count),\n"
        "                     warp (linear, log:A, reciprocal:A, rational:A, expinvpow:A,\n"
        "                     pow:A, log1psq:A, neglog:A), interp (linear or cubic)\n"
        "                     e.g. --axis t:lo=0,hi=inf,n=200,warp=rational:1\n"
        "  --method [TABLE=]NAME  generator method: g1 direct; renorm exact;\n"
        "                     conv energy (the default), exact or hp17 (e.g. conv=hp17)\n"
        "  --tol X            target maximum interpolation error; node counts are chosen\n"
        "                     to meet it and the achieved error is recorded\n"
        "  --cert-points N    points of each table's error certificate, 16..1000000\n"
        "                     (default: the table's preset); fewer generate faster and\n"
        "                     measure the recorded error more coarsely\n"
        "  --dtype T          f32 or f64 (ctd, hdf5, header), half (exr only)\n"
        "  --threads N        worker threads, 0 = every CPU this process may use (default);\n"
        "                     the output bytes do not depend on N\n"
        "  --dry-run          print each table's axes and sizes (computes no value);\n"
        "                     write nothing\n"
        "  --scene FILE       derive tables and ranges from a scene file (docs/scene.md)\n"
        "\n"
        "Output:\n"
        "  -o, --output FILE  output path (default ctd-<tables>-<range>.<ext>,\n"
        "                     ctd-scene-<name>.<ext> with --scene)\n"
        "  --format F         ctd (default), exr, hdf5 or header\n"
        "  -q, --quiet        no progress bar and no summary\n"
        "  -h, --help         this help;  -V, --version   the version\n"
        "\n"
        "Exit status: 0 success, 1 failure, 2 usage error.  See ctdgen(1).\n");
}

static int table_index(const char *id)
{
    int i;
    for (i = 0; i < N_TABLES; i++)
        if (strcmp(id, TABLE_ID(i)) == 0)
            return i;
    return -1;
}

static int table_has_axis(int ti, const char *name)
{
    const char *const *axes = ctd_gen_axes(TABLE_ID(ti));
    int k;
    for (k = 0; axes != NULL && axes[k] != NULL; k++)
        if (strcmp(axes[k], name) == 0)
            return 1;
    return 0;
}

static int parse_tables(options *o, const char *val)
{
    char buf[128];
    char *tok, *save = NULL;
    if (strlen(val) >= sizeof buf)
        return -1;
    strcpy(buf, val);
    for (tok = strtok_r(buf, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        int ti;
        if (strcmp(tok, "all") == 0) {
            for (ti = 0; ti < N_TABLES; ti++)
                o->want[ti] = 1;
            continue;
        }
        ti = table_index(tok);
        if (ti < 0)
            return -1;
        o->want[ti] = 1;
    }
    return 0;
}

/* ---- the progress bar: stderr, only when it is a terminal ------------- */

typedef struct progress {
    int enabled;
    char label[48];
    double t_stage, t_last;
    char stage[64];
    int drawn;
} progress;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void fmt_time(char *buf, size_t len, double s)
{
    unsigned t;
    if (!(s >= 0.0) || s > 360000.0) {
        snprintf(buf, len, "--:--");
        return;
    }
    t = (unsigned)(s + 0.5); /* < 360000 */
    if (t >= 3600)
        snprintf(buf, len, "%u:%02u:%02u", t / 3600, (t / 60) % 60, t % 60);
    else
        snprintf(buf, len, "%u:%02u", t / 60, t % 60);
}

static void progress_cb(void *user, const char *stage, double fraction)
{
    progress *pr = user;
    double t = now_s(), elapsed;
    char bar[21], el[32], left[32];
    int i, fill;
    if (!pr->enabled)
        return;
    if (stage == NULL)
        stage = "";
    if (strncmp(pr->stage, stage, sizeof pr->stage - 1) != 0) {
        snprintf(pr->stage, sizeof pr->stage, "%s", stage);
        pr->t_stage = t;
        pr->t_last = 0.0;
    }
    if (!(fraction >= 0.0))
        fraction = 0.0;
    if (fraction > 1.0)
        fraction = 1.0;
    if (t - pr->t_last < 0.1 && fraction < 1.0)
        return;
    pr->t_last = t;
    elapsed = t - pr->t_stage;
    fill = (int)(fraction * 20.0);
    for (i = 0; i < 20; i++)
        bar[i] = i < fill ? '#' : '.';
    bar[20] = '\0';
    fmt_time(el, sizeof el, elapsed);
    fmt_time(left, sizeof left, fraction > 0.0 ? elapsed * (1.0 - fraction) / fraction : -1.0);
    fprintf(stderr, "\r%s %-26.26s [%s] %3d%%  %s done, %s left \033[K", pr->label, stage, bar,
            (int)(fraction * 100.0), el, left);
    fflush(stderr);
    pr->drawn = 1;
}

static void progress_end(progress *pr)
{
    if (pr->enabled && pr->drawn) {
        fprintf(stderr, "\r\033[K");
        fflush(stderr);
    }
    pr->drawn = 0;
}

/* ---- option parsing -------------------------------------------------- */

static int parse_dtype(const char *s)
{
    if (strcmp(s, "f32") == 0)
        return CTD_F32;
    if (strcmp(s, "f64") == 0)
        return CTD_F64;
    if (strcmp(s, "half") == 0 || strcmp(s, "f16") == 0)
        return CTDEXP_HALF;
    return 0;
}

static const char *const value_opts[] = {
    "--table", "--range", "--output", "--axis", "--method", "--tol", "--dtype",
    "--threads", "--info", "--format", "--scene", "--input", "--cert-points", NULL};

/* Parses argv into *o and builds the recorded command: "ctdgen" followed by
 * the arguments, shell-quoted, minus the options that cannot change the
 * output bytes (--threads N, --quiet).  Returns -1 on success, else the
 * exit status to return. */
static int parse_args(int argc, char **argv, options *o, char **command)
{
    size_t clen = 0, ccap = 0;
    unsigned seen_once = 0;
    int i;
    memset(o, 0, sizeof *o);
    o->tol = 0.0;
    o->format = FMT_CTD;
    *command = NULL;
    if (ctdcli_append_quoted(command, &clen, &ccap, "ctdgen") != 0)
        return failure("out of memory");
    for (i = 1; i < argc; i++) {
        /* Options that take one value: given twice, the first would be
         * dropped without a word. */
        static const char *const once[] = {"--table", "--range", "--output", "--tol",
                                           "--dtype", "--threads", "--info", "--format",
                                           "--scene", "--input", "--compare", "--dry-run",
                                           "--cert-points", NULL};
        const char *a = argv[i], *v = NULL;
        char name[32];
        int first = i, record = 1, j;
        if (strcmp(a, "-o") == 0) {
            a = "--output";
        }
        /* Split --name=value; fetch the value of value-taking options. */
        {
            const char *eq = strncmp(a, "--", 2) == 0 ? strchr(a, '=') : NULL;
            size_t nl = eq ? (size_t)(eq - a) : strlen(a);
            int takes = 0;
            if (nl >= sizeof name)
                nl = sizeof name - 1;
            memcpy(name, a, nl);
            name[nl] = '\0';
            for (j = 0; value_opts[j] != NULL; j++)
                if (strcmp(name, value_opts[j]) == 0)
                    takes = 1;
            if (eq != NULL && !takes)
                return usage_error("option %s takes no value", name);
            if (takes) {
                if (eq != NULL)
                    v = eq + 1;
                else if (i + 1 < argc)
                    v = argv[++i];
                else
                    return usage_error("option %s needs a value", name);
            }
        }
        for (j = 0; once[j] != NULL; j++)
            if (strcmp(name, once[j]) == 0) {
                if (seen_once & (1u << j))
                    return usage_error("option %s given twice", name);
                seen_once |= 1u << j;
            }
        if (strcmp(name, "-h") == 0 || strcmp(name, "--help") == 0) {
            print_help();
            return CTDCLI_EXIT_OK;
        } else if (strcmp(name, "-V") == 0 || strcmp(name, "--version") == 0) {
            printf("ctdgen %s (libctd %s, format %d.%d)\n", CTD_VERSION_STRING, ctd_version(),
                   CTD_FORMAT_MAJOR, CTD_FORMAT_MINOR);
            return CTDCLI_EXIT_OK;
        } else if (strcmp(name, "-q") == 0 || strcmp(name, "--quiet") == 0) {
            o->quiet = 1;
            record = 0;
        } else if (strcmp(name, "--dry-run") == 0) {
            o->dry_run = 1;
        } else if (strcmp(name, "--table") == 0) {
            if (parse_tables(o, v) != 0)
                return usage_error(
                    "--table '%s': expected g1, renorm, conv, lobe, all or a comma list", v);
            o->have_table = 1;
        } else if (strcmp(name, "--range") == 0) {
            if (strcmp(v, "hp17") != 0 && strcmp(v, "default") != 0 && strcmp(v, "compact") != 0)
                return usage_error("--range '%s': expected hp17, default or compact", v);
            o->range = v;
            o->have_range = 1;
        } else if (strcmp(name, "--output") == 0) {
            if (*v == '\0')
                return usage_error("empty output name");
            o->output = v;
        } else if (strcmp(name, "--axis") == 0) {
            char err[256];
            if (o->n_axis == MAX_AXIS_OPTS)
                return usage_error("more than %d --axis options", MAX_AXIS_OPTS);
            if (ctdcli_parse_axis(v, &o->axis[o->n_axis], err, sizeof err) != 0)
                return usage_error("%s", err);
            o->n_axis++;
        } else if (strcmp(name, "--method") == 0) {
            const char *eq = strchr(v, '=');
            if (o->n_method == MAX_METHOD_OPTS)
                return usage_error("more than %d --method options", MAX_METHOD_OPTS);
            if (eq != NULL) {
                size_t tl = (size_t)(eq - v);
                if (tl == 0 || tl >= sizeof o->method[0].table || eq[1] == '\0')
                    return usage_error("--method '%s': expected NAME or TABLE=NAME", v);
                memcpy(o->method[o->n_method].table, v, tl);
                o->method[o->n_method].table[tl] = '\0';
                if (table_index(o->method[o->n_method].table) < 0)
                    return usage_error("--method '%s': unknown table", v);
                o->method[o->n_method].name = eq + 1;
            } else {
                if (*v == '\0')
                    return usage_error("--method needs a name");
                o->method[o->n_method].table[0] = '\0';
                o->method[o->n_method].name = v;
            }
            o->n_method++;
        } else if (strcmp(name, "--tol") == 0) {
            if (ctdcli_parse_double(v, &o->tol) != 0 || !(o->tol > 0.0 && o->tol <= 1.0))
                return usage_error("--tol '%s': expected a number in (0, 1]", v);
        } else if (strcmp(name, "--cert-points") == 0) {
            /* the library's range (ctd.h, ctd_gen_opts.cert_points) */
            if (ctdcli_parse_size(v, &o->cert_points) != 0 || o->cert_points < 16 ||
                o->cert_points > 1000000)
                return usage_error("--cert-points '%s': expected a count 16..1000000 (conv's "
                                   "and lobe's certificates record a median and a 99th "
                                   "percentile, which fewer points do not estimate)", v);
        } else if (strcmp(name, "--dtype") == 0) {
            o->dtype = parse_dtype(v);
            if (o->dtype == 0)
                return usage_error("--dtype '%s': expected f32, f64 or half", v);
        } else if (strcmp(name, "--threads") == 0) {
            size_t n;
            if (ctdcli_parse_size(v, &n) != 0 || n > 4096)
                return usage_error("--threads '%s': expected a count 0..4096", v);
            o->threads = (int)n;
            record = 0;
        } else if (strcmp(name, "--info") == 0) {
            o->info = v;
        } else if (strcmp(name, "--compare") == 0) {
            if (i + 2 >= argc)
                return usage_error("--compare needs two files");
            o->cmp_a = argv[i + 1];
            o->cmp_b = argv[i + 2];
            i += 2;
        } else if (strcmp(name, "--format") == 0) {
            int f;
            for (f = 0; f < 4; f++)
                if (strcmp(v, fmt_names[f]) == 0)
                    break;
            if (f == 4)
                return usage_error("--format '%s': expected ctd, exr, hdf5 or header", v);
            o->format = f;
        } else if (strcmp(name, "--scene") == 0) {
            o->scene = v;
        } else if (strcmp(name, "--input") == 0) {
            o->input = v;
        } else if (a[0] == '-') {
            return usage_error("unknown option '%s'", a);
        } else {
            return usage_error("unexpected argument '%s'", a);
        }
        if (record)
            for (j = first; j <= i; j++)
                if (ctdcli_append(command, &clen, &ccap, " ") != 0 ||
                    ctdcli_append_quoted(command, &clen, &ccap, argv[j]) != 0)
                    return failure("out of memory");
    }
    return -1;
}

/* ---- generation -------------------------------------------------------- */

typedef struct plan {
    int ti;
    ctdcli_axis_opt ax[MAX_AXIS_OPTS + 8];
    size_t n_ax;
    ctd_axis_override ov[MAX_AXIS_OPTS + 8];
    const char *method;
    double tol; /* --scene without --tol: the preset's target (0: none) */
} plan;

/* Collects the overrides for table ti: scene ranges first, then --axis
 * options (which win field by field). */
static int build_plan(const options *o, const ctdcli_scene_ranges *sr, int ti, plan *pl)
{
    size_t i, j;
    const char *id = TABLE_ID(ti);
    memset(pl, 0, sizeof *pl);
    pl->ti = ti;
    if (sr != NULL)
        pl->n_ax = ctdcli_scene_overrides(sr, id, pl->ax, MAX_AXIS_OPTS);
    for (i = 0; i < o->n_axis; i++) {
        const ctdcli_axis_opt *a = &o->axis[i];
        if (a->table[0] != '\0' && strcmp(a->table, id) != 0)
            continue;
        if (!table_has_axis(ti, a->name))
            continue;
        for (j = 0; j < pl->n_ax; j++)
            if (strcmp(pl->ax[j].name, a->name) == 0)
                break;
        if (j == pl->n_ax) {
            pl->ax[pl->n_ax] = *a;
            snprintf(pl->ax[pl->n_ax].table, sizeof pl->ax[0].table, "%s", id);
            pl->n_ax++;
        } else {
            ctdcli_axis_merge(&pl->ax[j], a);
        }
    }
    for (j = 0; j < pl->n_ax; j++) {
        ctdcli_axis_opt *a = &pl->ax[j];
        /* A single-valued range gets one node unless the user said otherwise. */
        if (!isnan(a->lo) && !isnan(a->hi) && a->lo == a->hi && a->n > 1)
            return usage_error("--axis %s.%s: lo == hi needs n=1", id, a->name);
        if (!isnan(a->lo) && !isnan(a->hi) && a->lo > a->hi)
            return usage_error("--axis %s.%s: lo > hi after merging with the scene range", id,
                               a->name);
        pl->ov[j].name = a->name;
        pl->ov[j].lo = a->lo;
        pl->ov[j].hi = a->hi;
        pl->ov[j].n = a->n;
        pl->ov[j].warp = a->warp;
        pl->ov[j].warp_a = a->warp_a;
        pl->ov[j].interp = a->interp;
    }
    for (i = 0; i < o->n_method; i++)
        if (o->method[i].table[0] == '\0' || strcmp(o->method[i].table, id) == 0)
            pl->method = o->method[i].name;
    /* conv's hp17 range is HP17's fixed recipe (src/physics/conv.c ignores overrides
     * there); say so now rather than after an expensive generation. */
    if (strcmp(id, "conv") == 0 && pl->n_ax > 0 && o->range != NULL &&
        strcmp(o->range, "hp17") == 0)
        return usage_error("conv --range hp17 is HP17's fixed grid: --axis does not apply "
                           "(use --range default)");
    return -1;
}

/* Turns every single-valued axis request (lo == hi, n = 1) into the
 * 2-node interval [v, v (1 + 1e-6)], or [v (1 - 1e-6), v] for p at its
 * upper bound 5.  Returns the number of axes changed. */
static int widen_single(plan *pl)
{
    size_t j;
    int changed = 0;
    for (j = 0; j < pl->n_ax; j++) {
        ctdcli_axis_opt *a = &pl->ax[j];
        double v = a->lo;
        if (a->n != 1 || isnan(v) || a->lo != a->hi || !(v > 0.0))
            continue;
        if (strcmp(a->name, "p") == 0 && v * (1.0 + 1e-6) > 5.0)
            a->lo = v * (1.0 - 1e-6);
        else
            a->hi = v * (1.0 + 1e-6);
        a->n = 2;
        pl->ov[j].lo = a->lo;
        pl->ov[j].hi = a->hi;
        pl->ov[j].n = 2;
        changed++;
    }
    return changed;
}

/* After generation: every override must be visible in the result.  lo, hi
 * and n are those of the axis's clamp range: conv adds a pad node beyond
 * each end where its domain has room. */
static int check_overrides(const ctd_table *t, const plan *pl, double tol)
{
    size_t j;
    for (j = 0; j < pl->n_ax; j++) {
        const ctdcli_axis_opt *a = &pl->ax[j];
        ctd_axis ax = {0};
        int d, found = 0;
        for (d = 0; d < ctd_table_rank(t); d++) {
            size_t i, inside = 0;
            if (ctd_table_axis(t, d, &ax) != CTD_OK || strcmp(ax.name, a->name) != 0)
                continue;
            found = 1;
            for (i = 0; i < ax.n; i++)
                inside += ax.nodes[i] >= ax.clamp_lo && ax.nodes[i] <= ax.clamp_hi;
            /* a tolerance refines the counts it starts from */
            if ((a->n > 0 && inside != a->n && !(tol > 0.0)) ||
                (!isnan(a->lo) && ax.clamp_lo != a->lo) ||
                (!isnan(a->hi) && ax.clamp_hi != a->hi) ||
                (a->warp >= 0 && (ax.warp != a->warp || ax.warp_a != a->warp_a)))
                return failure("table %s: the generator did not apply the override of axis %s",
                               ctd_table_id(t), a->name);
        }
        if (!found)
            return failure("table %s has no axis '%s' (override not applied)", ctd_table_id(t),
                           a->name);
    }
    return 0;
}

/* After generation with --scene: the table must cover the scene's box. */
static int check_coverage(const ctd_table *t, const plan *pl)
{
    size_t j;
    for (j = 0; j < pl->n_ax; j++) {
        const ctdcli_axis_opt *a = &pl->ax[j];
        int d;
        for (d = 0; d < ctd_table_rank(t); d++) {
            ctd_axis ax = {0};
            if (ctd_table_axis(t, d, &ax) != CTD_OK || strcmp(ax.name, a->name) != 0)
                continue;
            if ((!isnan(a->lo) && ax.clamp_lo > a->lo) || (!isnan(a->hi) && ax.clamp_hi < a->hi))
                return failure("table %s: axis %s covers [%g, %g], the scene needs [%g, %g]",
                               ctd_table_id(t), ax.name, ax.clamp_lo, ax.clamp_hi, a->lo, a->hi);
        }
    }
    return 0;
}

static size_t table_bytes(const ctd_table *t, int dtype)
{
    size_t elem = dtype == CTD_F32 ? 4 : dtype == CTDEXP_HALF ? 2 : 8;
    return ctd_table_value_count(t) * elem;
}

/* The generator options of a plan; the caller adds detail, command,
 * progress and flags. */
static void plan_opts(const options *o, const plan *pl, int gen_dtype, ctd_gen_opts *g)
{
    ctd_gen_opts_init(g);
    g->range = o->range;
    g->method = pl->method;
    g->dtype = gen_dtype;
    g->threads = o->threads;
    g->tol = o->tol > 0.0 ? o->tol : pl->tol;
    g->cert_points = o->cert_points;
    g->n_overrides = pl->n_ax;
    g->overrides = pl->n_ax ? pl->ov : NULL;
}

/* A plan-only generation (CTD_GEN_PLAN, ctd.h): the axes, nodes and
 * channels the generation of pl starts from, with zero values, in
 * milliseconds.  Returns the status of ctd_generate. */
static int plan_table(const options *o, const plan *pl, int gen_dtype, ctd_table **out)
{
    ctd_gen_opts g;
    plan_opts(o, pl, gen_dtype, &g);
    g.flags = CTD_GEN_PLAN;
    return ctd_generate(TABLE_ID(pl->ti), &g, out);
}

/* The preset's error target a generator records ("1.000e-06" or "none"
 * in preset.target), 0 when it records none. */
static double preset_target(const ctd_table *t)
{
    const char *tv = ctd_table_meta_get(t, "preset.target");
    char *end;
    double v = tv != NULL ? strtod(tv, &end) : 0.0;
    return tv != NULL && end != tv && v > 0.0 && v <= 1.0 ? v : 0.0;
}

/* The warps of ctd.h, to measure what fraction of a preset's warped range
 * a scene's sub-range covers. */
static double warp_of(int warp, double a, double x)
{
    switch (warp) {
    case CTD_WARP_LINEAR: return x;
    case CTD_WARP_LOG: return log(x + a);
    case CTD_WARP_RECIPROCAL: return -1.0 / (x + a);
    case CTD_WARP_RATIONAL: return isinf(x) ? 1.0 : x / (x + a);
    case CTD_WARP_EXPINVPOW: return x <= 0.0 ? 0.0 : isinf(x) ? 1.0 : exp(-pow(x, -1.0 / a));
    case CTD_WARP_POW: return pow(x, a);
    case CTD_WARP_LOG1PSQ: return log1p((x / a) * (x / a));
    case CTD_WARP_NEGLOG: return x < a ? -log(a - x) : NAN;
    default: return NAN;
    }
}

/* After CTD_E_DOMAIN from a generation: names the overridden warp that is
 * undefined on its axis's range, learned from a plan without that warp.
 * Returns the exit status when it found one, else -1. */
static int explain_domain(const options *o, const plan *pl, int gen_dtype)
{
    size_t j;
    for (j = 0; j < pl->n_ax; j++) {
        plan q = *pl;
        ctd_table *t = NULL;
        int d, warp = pl->ax[j].warp;
        double a = pl->ax[j].warp_a;
        if (warp < 0)
            continue;
        q.ax[j].warp = -1;
        q.ov[j].warp = -1;
        if (plan_table(o, &q, gen_dtype, &t) != CTD_OK)
            continue;
        for (d = 0; d < ctd_table_rank(t); d++) {
            ctd_axis ax;
            double lo, hi, w0, w1;
            if (ctd_table_axis(t, d, &ax) != CTD_OK || strcmp(ax.name, pl->ax[j].name) != 0)
                continue;
            lo = ax.nodes[0];
            hi = ax.nodes[ax.n - 1];
            w0 = warp_of(warp, a, lo);
            w1 = warp_of(warp, a, hi);
            if (isnan(w0) || isnan(w1) || isinf(w0) || isinf(w1) || !(w0 < w1)) {
                const char *why =
                    warp == CTD_WARP_LOG || warp == CTD_WARP_RECIPROCAL ? "it needs x + A > 0"
                    : warp == CTD_WARP_NEGLOG ? "it needs x < A"
                                              : "it is not finite and increasing there";
                ctd_table_free(t);
                return usage_error("--axis %s.%s: warp=%s:%g is not defined on the axis's "
                                   "range [%g, %g]: %s", TABLE_ID(pl->ti),
                                   pl->ax[j].name, ctdexp_warp_name(warp), a, lo, hi, why);
            }
        }
        ctd_table_free(t);
    }
    return -1;
}

/* --scene sizing: a scene range that covers a fraction f of the preset's
 * axis (in the warped coordinate, where nodes are uniform) gets
 * ceil(f (N - 1)) + 1 nodes, at least 2: the preset's node spacing, hence
 * about its interpolation error, over the part of the axis the scene uses.
 * Axes the user sized with --axis n= keep that count.  The plan `preset`
 * holds only the user's --axis options. */
static int size_scene_plan(const options *o, plan *pl, const plan *preset, int gen_dtype)
{
    ctd_table *t = NULL;
    size_t j;
    int d, rc, user_grid = 0;
    /* --axis counts, warps or interpolation: the user chose the grid, as
     * without --scene, and the table records its error with no target. */
    for (j = 0; j < preset->n_ax; j++)
        if (preset->ax[j].n > 0 || preset->ax[j].warp >= 0 || preset->ax[j].interp != 0)
            user_grid = 1;
    if ((rc = plan_table(o, preset, gen_dtype, &t)) != CTD_OK)
        return failure("planning table %s failed: %s", TABLE_ID(pl->ti), ctd_strerror(rc));
    /* The scene's counts keep the preset's spacing only approximately
     * (layouts are not all uniform in the warp): hold the scene's table to
     * the preset's target, refining where the spacing falls short. */
    pl->tol = user_grid ? 0.0 : preset_target(t);
    for (j = 0; j < pl->n_ax; j++) {
        ctdcli_axis_opt *a = &pl->ax[j];
        if (a->n != 0 || isnan(a->lo) || isnan(a->hi))
            continue;
        for (d = 0; d < ctd_table_rank(t); d++) {
            ctd_axis ax = {0};
            double w0, w1, W0, W1, f;
            int warp;
            double wa;
            if (ctd_table_axis(t, d, &ax) != CTD_OK || strcmp(ax.name, a->name) != 0 || ax.n < 2)
                continue;
            warp = a->warp >= 0 ? a->warp : ax.warp;
            wa = a->warp >= 0 ? a->warp_a : ax.warp_a;
            w0 = warp_of(warp, wa, a->lo);
            w1 = warp_of(warp, wa, a->hi);
            W0 = warp_of(warp, wa, ax.nodes[0]);
            W1 = warp_of(warp, wa, ax.nodes[ax.n - 1]);
            f = (w1 - w0) / (W1 - W0);
            if (!isfinite(f) || !(f > 0.0))
                continue;
            if (f > 1.0)
                f = 1.0;
            a->n = (size_t)ceil(f * (double)(ax.n - 1) - 1e-9) + 1;
            if (a->n < 2)
                a->n = 2;
            pl->ov[j].n = a->n;
        }
    }
    ctd_table_free(t);
    return 0;
}

/* Generates table pl (flags: 0, or CTD_GEN_PLAN for --dry-run): *t on
 * success (returns -1), else the exit status after saying why.  A scene's
 * single-valued axes are widened when the generator needs two nodes. */
static int generate(const options *o, plan *pl, int have_scene, int gen_dtype, unsigned flags,
                    const char *command, progress *pr, ctd_table **t)
{
    const char *id = TABLE_ID(pl->ti);
    ctd_gen_opts g;
    char why[512];
    int rc, status;
    why[0] = '\0';
    plan_opts(o, pl, gen_dtype, &g);
    g.detail = why;
    g.detail_size = sizeof why;
    g.command = command;
    g.flags = flags;
    if (pr != NULL) {
        g.progress = progress_cb;
        g.progress_user = pr;
        pr->stage[0] = '\0';
    }
    rc = ctd_generate(id, &g, t);
    if (pr != NULL)
        progress_end(pr);
    if ((rc == CTD_E_LIMIT || rc == CTD_E_INVAL) && have_scene && widen_single(pl) > 0) {
        /* Some generators need two nodes per axis: a single scene value
         * v becomes the 2-node interval [v, v (1 + 1e-6)]. */
        if (!o->quiet)
            fprintf(stderr, "%s: table %s needs 2 nodes per axis: single-valued scene "
                            "ranges widened by 1e-6 (relative)\n", progname, id);
        rc = ctd_generate(id, &g, t);
        if (pr != NULL)
            progress_end(pr);
    }
    if (rc == CTD_E_DOMAIN && (status = explain_domain(o, pl, gen_dtype)) >= 0)
        return status;
    if ((rc == CTD_E_NOCONV || rc == CTD_E_LIMIT) && g.tol > 0.0)
        return failure("generating table %s: the error target %.3g (%s) was not met: %s", id,
                       g.tol, o->tol > 0.0 ? "--tol" : "the preset's",
                       why[0] ? why : ctd_strerror(rc));
    if (rc != CTD_OK)
        return failure("generating table %s: %s", id, why[0] ? why : ctd_strerror(rc));
    if (check_overrides(*t, pl, g.tol) != 0 || (have_scene && check_coverage(*t, pl) != 0)) {
        ctd_table_free(*t);
        *t = NULL;
        return CTDCLI_EXIT_FAIL;
    }
    return -1;
}

/* --dry-run: a plan-only generation (CTD_GEN_PLAN) of every table, whose
 * axes, counts and sizes are printed: those of the real run, unless a
 * target (--tol, or the preset's for --scene) refines the counts.  No
 * value is computed, so it takes milliseconds.  See docs/ctdgen.md. */
static int dry_run(const options *o, plan *plans, size_t nplans, int have_scene, int gen_dtype,
                   int out_dtype, const char *out_path)
{
    size_t k;
    double total_bytes = 0.0, total_mem = 0.0;
    printf("dry run: nothing is written\n");
    printf("output: %s (format %s)\n", out_path, fmt_names[o->format]);
    for (k = 0; k < nplans; k++) {
        plan *pl = &plans[k];
        ctd_table *t = NULL;
        double bytes, mem;
        size_t nodes;
        int d, nch, status;
        if ((status = generate(o, pl, have_scene, gen_dtype, CTD_GEN_PLAN, NULL, NULL, &t)) >= 0)
            return status;
        printf("\ntable %s%s%s:\n", TABLE_ID(pl->ti), pl->method ? " method " : "",
               pl->method ? pl->method : "");
        for (d = 0; d < ctd_table_rank(t); d++) {
            ctd_axis ax = {0};
            char lo[32], hi[32];
            ctd_table_axis(t, d, &ax);
            ctdexp_fmt_double(lo, sizeof lo, ax.clamp_lo, 6);
            ctdexp_fmt_double(hi, sizeof hi, ax.clamp_hi, 6);
            printf("  axis %-10s [%s, %s] warp %s", ax.name, lo, hi, ctdexp_warp_name(ax.warp));
            if (ax.warp != CTD_WARP_LINEAR)
                printf(":%g", ax.warp_a);
            printf("  n %lu%s\n", (unsigned long)ax.n,
                   o->tol > 0.0   ? " (start; --tol may refine)"
                   : pl->tol > 0.0 ? " (start; the preset's target may refine)"
                                   : "");
        }
        nch = ctd_table_nchannels(t);
        nodes = ctd_table_value_count(t) / (size_t)nch;
        bytes = (double)table_bytes(t, out_dtype);
        mem = (double)ctd_table_value_count(t) * 8.0;
        printf("  %lu nodes x %d channel%s: %.3g MB on disk (%.0f bytes of values), %.3g MB in "
               "memory\n", (unsigned long)nodes, nch, nch == 1 ? "" : "s", bytes / 1e6, bytes,
               mem / 1e6);
        total_bytes += bytes;
        total_mem += mem;
        ctd_table_free(t);
    }
    printf("\ntotal: %.3g MB on disk, %.3g MB in memory\n", total_bytes / 1e6, total_mem / 1e6);
    return CTDCLI_EXIT_OK;
}

static int write_output(const ctd_file *f, const options *o, int out_dtype, const char *path,
                        const char *command)
{
    char err[512];
    int rc;
    err[0] = '\0';
    switch (o->format) {
    case FMT_CTD:
        rc = ctd_file_write(f, path, err, sizeof err);
        if (rc != CTD_OK)
            return failure("cannot write: %s (%s)", err[0] ? err : path, ctd_strerror(rc));
        return 0;
    case FMT_EXR:
        rc = ctdexp_export_exr(f, path, out_dtype, command, err, sizeof err);
        break;
    case FMT_HDF5:
        rc = ctdexp_export_hdf5(f, path, out_dtype, command, err, sizeof err);
        break;
    default:
        rc = ctdexp_export_header(f, path, out_dtype, command, err, sizeof err);
        break;
    }
    if (rc != 0)
        return failure("%s: %s", path, err[0] ? err : "export failed");
    return 0;
}

static void summary(const ctd_table *t, double secs)
{
    const char *lobe_max, *lobe_med;
    size_t k;
    int d;
    fprintf(stderr, "%s: %s", progname, ctd_table_id(t));
    for (d = 0; d < ctd_table_rank(t); d++) {
        ctd_axis ax = {0};
        ctd_table_axis(t, d, &ax);
        fprintf(stderr, "%s%lu", d ? "x" : " ", (unsigned long)ax.n);
    }
    fprintf(stderr, " in %.2f s", secs);
    lobe_max = ctd_table_meta_get(t, "error.lobe_rel.max");
    lobe_med = ctd_table_meta_get(t, "error.lobe_rel.median");
    if (lobe_max != NULL && lobe_med != NULL) {
        /* conv's certificate: the relative error of the lobe the BRDF uses */
        fprintf(stderr, ", lobe error max %s, median %s\n", lobe_max, lobe_med);
        return;
    }
    for (k = 0; k < ctd_table_meta_count(t); k++) {
        const char *key, *val;
        if (ctd_table_meta_at(t, k, &key, &val) == CTD_OK &&
            strncmp(key, "error.max_abs.", 14) == 0)
            fprintf(stderr, ", max error %s %s", key + 14, val);
    }
    fputc('\n', stderr);
}

static char *default_output(const options *o, const char *scene_base)
{
    char buf[512];
    size_t len = 0;
    int ti, first = 1;
    if (o->input != NULL) {
        const char *slash = strrchr(o->input, '/');
        const char *base = slash ? slash + 1 : o->input;
        const char *dot = strrchr(base, '.');
        size_t bl = dot && dot != base ? (size_t)(dot - base) : strlen(base);
        snprintf(buf, sizeof buf, "%.*s.%s", (int)bl, base, fmt_ext[o->format]);
        if (strcmp(buf, base) == 0)
            snprintf(buf, sizeof buf, "%.*s-out.%s", (int)bl, base, fmt_ext[o->format]);
    } else if (scene_base != NULL) {
        snprintf(buf, sizeof buf, "ctd-scene-%s.%s", scene_base, fmt_ext[o->format]);
    } else {
        int all = 1;
        for (ti = 0; ti < N_TABLES; ti++)
            all &= o->want[ti];
        len = (size_t)snprintf(buf, sizeof buf, "ctd-");
        if (all) {
            len += (size_t)snprintf(buf + len, sizeof buf - len, "all");
        } else {
            for (ti = 0; ti < N_TABLES; ti++)
                if (o->want[ti]) {
                    len += (size_t)snprintf(buf + len, sizeof buf - len, "%s%s", first ? "" : "-",
                                            TABLE_ID(ti));
                    first = 0;
                }
        }
        snprintf(buf + len, sizeof buf - len, "-%s.%s", o->range ? o->range : "default",
                 fmt_ext[o->format]);
    }
    {
        char *s = malloc(strlen(buf) + 1);
        if (s != NULL)
            strcpy(s, buf);
        return s;
    }
}

static int run(int argc, char **argv)
{
    options o;
    char *command = NULL, *out_path = NULL, *scene_base = NULL;
    int rc, ti, modes, gen_dtype, out_dtype, status = CTDCLI_EXIT_FAIL;
    ctdcli_scene scene;
    ctdcli_scene_ranges sr;
    int have_scene = 0;
    plan *plans = NULL;
    size_t nplans = 0, k;
    ctd_file *file = NULL;
    progress pr;

    memset(&scene, 0, sizeof scene);
    rc = parse_args(argc, argv, &o, &command);
    if (rc >= 0) {
        free(command);
        return rc;
    }
    modes = (o.info != NULL) + (o.cmp_a != NULL) + (o.input != NULL) +
            (o.have_table || o.scene != NULL);
    if (modes == 0) {
        free(command);
        return usage_error("nothing to do: give --table, --scene, --input, --info or --compare");
    }
    if (modes > 1) {
        free(command);
        return usage_error("--info, --compare, --input and generation (--table/--scene) "
                           "exclude each other");
    }
    if (o.info != NULL) {
        free(command);
        return ctdcli_info(o.info, stdout, stderr);
    }
    if (o.cmp_a != NULL) {
        free(command);
        return ctdcli_compare(o.cmp_a, o.cmp_b, stdout, stderr);
    }

    if ((o.format == FMT_EXR && ctdexp_exr_missing() != NULL) ||
        (o.format == FMT_HDF5 && ctdexp_hdf5_missing() != NULL)) {
        free(command);
        return failure("--format %s: %s", fmt_names[o.format],
                       o.format == FMT_EXR ? ctdexp_exr_missing() : ctdexp_hdf5_missing());
    }

    /* Element types: gen_dtype is what the generator stores and measures,
     * out_dtype what is written. */
    if (o.dtype == CTDEXP_HALF && o.format != FMT_EXR) {
        free(command);
        return usage_error("--dtype half is only available with --format exr");
    }
    if (o.dtype == CTD_F64 && o.format == FMT_EXR) {
        free(command);
        return usage_error("EXR stores f32 or half pixels: use --dtype f32 or half");
    }
    out_dtype = o.dtype;
    if (out_dtype == 0)
        out_dtype = o.format == FMT_EXR || o.format == FMT_HEADER ? CTD_F32 : CTD_F64;
    gen_dtype = out_dtype == CTD_F64 ? CTD_F64 : CTD_F32;

    if (o.input != NULL) {
        if (o.n_axis || o.n_method || o.tol > 0 || o.cert_points || o.have_range ||
            o.dry_run) {
            free(command);
            return usage_error("--input converts a file: generation options do not apply");
        }
        if (o.format == FMT_CTD) {
            free(command);
            return usage_error("--input needs --format exr, hdf5 or header");
        }
        file = ctd_file_new();
        if (file == NULL) {
            free(command);
            return failure("out of memory");
        }
        rc = ctd_file_read(file, o.input);
        if (rc != CTD_OK) {
            status = failure("%s: %s (%s)", o.input, ctd_strerror(rc), ctd_file_detail(file));
            goto done;
        }
        if (o.dtype == 0 && o.format != FMT_EXR && o.format != FMT_HEADER) {
            /* Keep the stored precision. */
            out_dtype = CTD_F32;
            for (k = 0; k < ctd_file_count(file); k++)
                if (ctd_table_dtype(ctd_file_at(file, k)) == CTD_F64)
                    out_dtype = CTD_F64;
        }
        out_path = o.output ? NULL : default_output(&o, NULL);
        if (write_output(file, &o, out_dtype, o.output ? o.output : out_path, command) != 0)
            goto done;
        status = CTDCLI_EXIT_OK;
        goto done;
    }

    if (o.scene != NULL) {
        char err[600];
        const char *slash = strrchr(o.scene, '/'), *base = slash ? slash + 1 : o.scene;
        const char *dot = strrchr(base, '.');
        size_t bl = dot && dot != base ? (size_t)(dot - base) : strlen(base);
        if (o.have_table) {
            free(command);
            return usage_error("--scene chooses the tables itself; drop --table");
        }
        if (o.range != NULL && strcmp(o.range, "hp17") == 0) {
            free(command);
            return usage_error("--scene cannot use --range hp17 (its grids are fixed)");
        }
        if (ctdcli_scene_load(o.scene, &scene, err, sizeof err) != 0) {
            free(command);
            return failure("%s", err);
        }
        have_scene = 1;
        ctdcli_scene_ranges_of(&scene, &sr);
        o.want[0] = sr.need_g1;
        o.want[1] = sr.need_renorm;
        o.want[2] = sr.need_conv;
        scene_base = malloc(bl + 1);
        if (scene_base == NULL)
            goto oom;
        memcpy(scene_base, base, bl);
        scene_base[bl] = '\0';
    }

    /* Every --axis must name an axis of a selected table. */
    for (k = 0; k < o.n_axis; k++) {
        int hit = 0;
        for (ti = 0; ti < N_TABLES; ti++)
            if (o.want[ti] && (o.axis[k].table[0] == '\0' ||
                               strcmp(o.axis[k].table, TABLE_ID(ti)) == 0) &&
                table_has_axis(ti, o.axis[k].name))
                hit = 1;
        if (!hit) {
            status = usage_error("--axis %s%s%s: no selected table has that axis",
                                 o.axis[k].table, o.axis[k].table[0] ? "." : "", o.axis[k].name);
            goto done;
        }
    }
    for (k = 0; k < o.n_method; k++) {
        int sel = 0;
        for (ti = 0; ti < N_TABLES; ti++)
            sel += o.want[ti];
        if (o.method[k].table[0] == '\0' && sel > 1) {
            status = usage_error("with several tables give --method TABLE=NAME");
            goto done;
        }
        if (o.method[k].table[0] != '\0' && !o.want[table_index(o.method[k].table)]) {
            status = usage_error("--method %s=...: that table is not selected", o.method[k].table);
            goto done;
        }
        for (ti = 0; ti < N_TABLES; ti++) {
            const char *const *m = ctd_gen_methods(TABLE_ID(ti));
            char list[128];
            size_t len = 0;
            int j, ok = 0;
            if (!o.want[ti] || (o.method[k].table[0] != '\0' &&
                                strcmp(o.method[k].table, TABLE_ID(ti)) != 0))
                continue;
            list[0] = '\0';
            for (j = 0; m[j] != NULL; j++) {
                ok |= strcmp(m[j], o.method[k].name) == 0;
                len += (size_t)snprintf(list + len, sizeof list - len, "%s%s",
                                        j == 0 ? "" : m[j + 1] == NULL ? " or " : ", ", m[j]);
            }
            if (!ok) {
                status = usage_error("--method %s: table %s has method%s %s",
                                     o.method[k].name, TABLE_ID(ti), m[1] ? "s" : "", list);
                goto done;
            }
        }
    }

    plans = calloc(N_TABLES, sizeof *plans);
    if (plans == NULL)
        goto oom;
    for (ti = 0; ti < N_TABLES; ti++) {
        if (!o.want[ti])
            continue;
        rc = build_plan(&o, have_scene ? &sr : NULL, ti, &plans[nplans]);
        if (rc >= 0) {
            status = rc;
            goto done;
        }
        if (have_scene) {
            plan preset;
            if (build_plan(&o, NULL, ti, &preset) >= 0 ||
                size_scene_plan(&o, &plans[nplans], &preset, gen_dtype) != 0)
                goto done;
        }
        nplans++;
    }
    out_path = default_output(&o, scene_base);
    if (out_path == NULL)
        goto oom;
    if (o.output != NULL) {
        free(out_path);
        out_path = malloc(strlen(o.output) + 1);
        if (out_path == NULL)
            goto oom;
        strcpy(out_path, o.output);
    }
    if (have_scene && !o.quiet) {
        fprintf(stderr, "%s: scene %s: %lu material%s, %lu diffracting, %lu wavelength%s; tables:",
                progname, o.scene, (unsigned long)scene.n_mat, scene.n_mat == 1 ? "" : "s",
                (unsigned long)sr.n_diffracting, (unsigned long)scene.n_wl,
                scene.n_wl == 1 ? "" : "s");
        for (k = 0; k < nplans; k++)
            fprintf(stderr, " %s", TABLE_ID(plans[k].ti));
        fputc('\n', stderr);
    }
    {
        /* also for --dry-run, which then fails as the real run would */
        char why[600];
        if (ctd_file_check_dir(out_path, why, sizeof why) != CTD_OK) {
            status = failure("%s (nothing generated)", why);
            goto done;
        }
    }
    if (o.dry_run) {
        status = dry_run(&o, plans, nplans, have_scene, gen_dtype, out_dtype, out_path);
        goto done;
    }
    file = ctd_file_new();
    if (file == NULL)
        goto oom;
    memset(&pr, 0, sizeof pr);
    pr.enabled = !o.quiet && isatty(2);
    for (k = 0; k < nplans; k++) {
        plan *pl = &plans[k];
        const char *id = TABLE_ID(pl->ti);
        ctd_table *t = NULL;
        double t0 = now_s();
        snprintf(pr.label, sizeof pr.label, "%s (%lu/%lu)", id, (unsigned long)(k + 1),
                 (unsigned long)nplans);
        if ((status = generate(&o, pl, have_scene, gen_dtype, 0, command, &pr, &t)) >= 0)
            goto done;
        status = CTDCLI_EXIT_FAIL;
        if (have_scene) {
            rc = ctd_table_meta_set(t, "scene", o.scene);
            if (rc != CTD_OK) {
                ctd_table_free(t);
                status = failure("table %s: metadata: %s", id, ctd_strerror(rc));
                goto done;
            }
        }
        if (!o.quiet)
            summary(t, now_s() - t0);
        rc = ctd_file_add(file, t);
        if (rc != CTD_OK) {
            status = failure("table %s: %s", id, ctd_strerror(rc));
            goto done;
        }
    }
    if (write_output(file, &o, out_dtype, out_path, command) != 0)
        goto done;
    if (!o.quiet) {
        size_t bytes = 0;
        for (k = 0; k < ctd_file_count(file); k++)
            bytes += table_bytes(ctd_file_at(file, k), out_dtype);
        fprintf(stderr, "%s: wrote %s (%lu table%s, %.3g MB of values)\n", progname, out_path,
                (unsigned long)ctd_file_count(file), ctd_file_count(file) == 1 ? "" : "s",
                (double)bytes / 1e6);
    }
    status = CTDCLI_EXIT_OK;
    goto done;
oom:
    status = failure("out of memory");
done:
    ctd_file_free(file);
    free(plans);
    free(out_path);
    free(scene_base);
    free(command);
    ctdcli_scene_free(&scene);
    return status;
}

int main(int argc, char **argv)
{
    int status = run(argc, argv);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "%s: error writing standard output\n", progname);
        return CTDCLI_EXIT_FAIL;
    }
    return status;
}
