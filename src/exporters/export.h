/*
 * export.h - the exporters of src/exporters: a ctd_file written as OpenEXR,
 * HDF5 or a C header, and the helpers they share with ctdgen's --info.
 * Not part of libctd: these modules use only the public API of ctd.h, and
 * only ctdgen links them (with OpenEXRCore and HDF5).  Names start with
 * ctdexp_.
 *
 * Modules:
 *   export_common.c  decoded channel values, node coordinates, names, temp names
 *   export_exr.c     --format exr    (OpenEXRCore)
 *   export_hdf5.c    --format hdf5   (HDF5 C API + H5DS)
 *   export_header.c  --format header (a generated C header)
 */
#ifndef CTDEXP_H
#define CTDEXP_H

#include <stddef.h>
#include <stdio.h>

#include "ctd.h"

/* Name of a warp ("linear", ...; indexed by enum ctd_warp), "unknown" for
 * anything else; CTDEXP_WARP_COUNT names exist. */
#define CTDEXP_WARP_COUNT 8
const char *ctdexp_warp_name(int warp);

/* Number formatting that never prints "nan": %.*g, with "inf"/"-inf". */
void ctdexp_fmt_double(char *buf, size_t len, double x, int digits);

/* The channel value x of a stored value v under a channel encoding of
 * ctd.h (identity x = v, log1m x = 1 - exp(-v), log x = exp(v)). */
double ctdexp_decode(int encoding, double v);
const char *ctdexp_encoding_name(int encoding);
/* The table's channel values at its nodes (stored values decoded), in the
 * layout of ctd_table_values(): malloc'd, caller frees; NULL when out of
 * memory. */
double *ctdexp_channel_values(const ctd_table *t);

/* Absolute coordinates of node (idx[0..rank-1]) of t: relative axes are
 * multiplied by their knot function of the axis they refer to. */
void ctdexp_node_coords(const ctd_table *t, const size_t *idx, double *coords);

/* ---- exports -------------------------------------------------------- */

/* Export element types: CTD_F32, CTD_F64 or CTDEXP_HALF. */
#define CTDEXP_HALF 16

/* Each writes every table of f to path through a temporary file in the
 * same directory and a rename.  On failure returns -1, removes the
 * temporary and writes a one-line reason into err. */
int ctdexp_export_exr(const ctd_file *f, const char *path, int dtype,
                      const char *command, char *err, size_t errlen);
int ctdexp_export_hdf5(const ctd_file *f, const char *path, int dtype,
                       const char *command, char *err, size_t errlen);
int ctdexp_export_header(const ctd_file *f, const char *path, int dtype,
                         const char *command, char *err, size_t errlen);
/* NULL when this build has the exporter's library, else the sentence
 * ctdexp_export_exr / _hdf5 would fail with (the Makefile's HAVE_EXR=0,
 * HAVE_HDF5=0), so that ctdgen can refuse before generating. */
const char *ctdexp_exr_missing(void);
const char *ctdexp_hdf5_missing(void);

/* A temporary name "DIR/.BASE.tmp.PID" next to path (malloc'd). */
char *ctdexp_temp_name(const char *path);

#endif
