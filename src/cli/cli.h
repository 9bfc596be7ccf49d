/*
 * cli.h - declarations shared by the modules of the ctdgen command line
 * (the .c files in src/cli).  Not part of libctd: these modules use only the public API
 * of src/ctd.h.  Cross-module names start with ctdcli_; everything else in
 * the CLI is static.
 *
 * Modules:
 *   args.c          number / warp / --axis parsing, command-line quoting
 *   scene.c         the scene file parser and the parameter ranges a scene needs
 *   inspect.c       --info and --compare
 *   (the exporters behind --format live in src/exporters, export.h)
 *   ctdgen.c        main(): option parsing, generation, output
 */
#ifndef CTDCLI_H
#define CTDCLI_H

#include <stddef.h>
#include <stdio.h>

#include "ctd.h"
#include "exporters/export.h"

/* Exit statuses of ctdgen. */
#define CTDCLI_EXIT_OK 0
#define CTDCLI_EXIT_FAIL 1
#define CTDCLI_EXIT_USAGE 2

/* ---- args.c --------------------------------------------------------- */

/* Parses a finite or infinite double ("inf", "+inf", "infinity"; NaN is
 * rejected).  The whole string must be consumed.  0 on success, -1 else. */
int ctdcli_parse_double(const char *s, double *out);
/* Parses a decimal unsigned count (no sign, no trailing junk). */
int ctdcli_parse_size(const char *s, size_t *out);
/* Parses a warp "NAME" or "NAME:A" (linear, log, reciprocal, rational,
 * expinvpow, pow); linear takes no parameter, the others require one. */
int ctdcli_parse_warp(const char *s, int *warp, double *a);

/* One --axis option: [TABLE.]AXIS:key=value[,key=value...] with keys
 * lo, hi, n, warp.  An empty table means "every table that has the axis". */
typedef struct ctdcli_axis_opt {
    char table[16];
    char name[32];
    double lo, hi;  /* NaN = keep the preset */
    size_t n;       /* 0 = keep */
    int warp;       /* -1 = keep */
    double warp_a;
    int interp;     /* 0 = keep, 1 linear, 3 cubic */
} ctdcli_axis_opt;

/* Parses one --axis value into *out.  On failure returns -1 and writes a
 * one-line reason (without newline) into err. */
int ctdcli_parse_axis(const char *spec, ctdcli_axis_opt *out, char *err, size_t errlen);

/* Merges src into dst field by field (fields set in src win). */
void ctdcli_axis_merge(ctdcli_axis_opt *dst, const ctdcli_axis_opt *src);

/* Appends s to the growing buffer *buf (length *len, capacity *cap) with
 * POSIX shell quoting when it contains anything outside [A-Za-z0-9_@%+=:,./-]
 * (single quotes, ' written as '\'').  Returns -1 when out of memory. */
int ctdcli_append_quoted(char **buf, size_t *len, size_t *cap, const char *s);
/* Appends s verbatim; same contract. */
int ctdcli_append(char **buf, size_t *len, size_t *cap, const char *s);


/* ---- scene.c -------------------------------------------------------- */

typedef struct ctdcli_material {
    char name[64];
    int line;                 /* line of its [material NAME] header */
    double beta[2];           /* [lo, hi]; a single value has lo == hi   */
    double p[2];
    double sigma_s[2];        /* micrometres                              */
    double b[2];              /* micrometres (correlation length)         */
    double c[2];
    size_t n_eta, n_k, n_albedo; /* 0, 1 or the number of wavelengths     */
    double eta[64], k[64], albedo[64];
} ctdcli_material;

#define CTDCLI_MAX_WAVELENGTHS 64

typedef struct ctdcli_scene {
    size_t n_wl;
    double wl[CTDCLI_MAX_WAVELENGTHS]; /* micrometres */
    size_t n_mat;
    ctdcli_material *mat;
} ctdcli_scene;

/* Parses scene text (see docs/scene.md).  fname is used in messages only.
 * On failure returns -1, leaves *sc empty and writes
 * "FILE:LINE: field 'F': reason" into err. */
int ctdcli_scene_parse(const char *text, size_t len, const char *fname,
                       ctdcli_scene *sc, char *err, size_t errlen);
/* Reads and parses a scene file; same contract. */
int ctdcli_scene_load(const char *path, ctdcli_scene *sc, char *err, size_t errlen);
void ctdcli_scene_free(ctdcli_scene *sc);

/* The parameter box the materials of a scene reach, over all angles and
 * every listed wavelength (docs/physics.md: b/lambda, u = (b/lambda) cos theta_d). */
typedef struct ctdcli_scene_ranges {
    int need_g1, need_renorm, need_conv;
    double g1_p[2];                          /* all materials            */
    double renorm_sin[2], renorm_b[2], renorm_c[2]; /* diffracting ones  */
    double conv_p[2], conv_beta[2], conv_c[2], conv_u[2];
    size_t n_diffracting;
} ctdcli_scene_ranges;

int ctdcli_scene_ranges_of(const ctdcli_scene *sc, ctdcli_scene_ranges *r);

/* Turns the ranges into --axis style overrides for table `id`
 * ("g1", "renorm", "conv").  Writes at most max entries, returns the count
 * (0 when the table is not needed). */
size_t ctdcli_scene_overrides(const ctdcli_scene_ranges *r, const char *id,
                              ctdcli_axis_opt *out, size_t max);


/* ---- inspect.c ------------------------------------------------------ */

/* Prints what the file at path holds to out.  Returns 0, or 1 after
 * printing "ctdgen: PATH: reason (detail)" to err. */
int ctdcli_info(const char *path, FILE *out, FILE *err);
/* Compares two files table by table and channel by channel. */
int ctdcli_compare(const char *path_a, const char *path_b, FILE *out, FILE *err);


#endif
