/*
 * export_header.c - `ctdgen --format header`: the tables as a C header for
 * engines that embed them (C99 and C++).
 *
 * For every table ID the header defines CTD_<ID>_RANK, CTD_<ID>_NCHANNELS,
 * CTD_<ID>_N_<AXIS>, CTD_<ID>_NVALUES, and static const arrays
 *   ctd_<id>_<axis>_nodes[]      node positions (double; +inf as HUGE_VAL)
 *   ctd_<id>_values[]            float or double, row-major: axis 0 slowest,
 *                                channel fastest (as in ctd_table_values())
 *   ctd_<id>_axis_names/units/warps/warp_a/interp/clamp_lo/clamp_hi, channel names
 * and, for a relative axis, ctd_<id>_<axis>_rel_x/_rel_y knots with the
 * index of the axis they refer to.  The file says DO NOT EDIT and records
 * the command that made it.  Large tables make large headers: engines that
 * can read files should load the .ctd file instead.
 */
#include "exporters/export.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static void ident(char *out, size_t len, const char *s, int upper)
{
    size_t i;
    for (i = 0; s[i] && i + 1 < len; i++) {
        char ch = s[i];
        if (!((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9')))
            ch = '_';
        if (upper && ch >= 'a' && ch <= 'z')
            ch = (char)(ch - 'a' + 'A');
        if (!upper && ch >= 'A' && ch <= 'Z')
            ch = (char)(ch - 'A' + 'a');
        out[i] = ch;
    }
    out[i] = '\0';
}

/* A C floating literal that reads back exactly: %.9g for float, %.17g for
 * double, always with '.' or an exponent so that the 'f' suffix is valid. */
static void literal(char *buf, size_t len, double x, int is_float)
{
    size_t n;
    if (isinf(x)) {
        snprintf(buf, len, x > 0 ? "HUGE_VAL" : "-HUGE_VAL");
        return;
    }
    if (isnan(x))
        x = 0.0; /* never produced by libctd; keeps the header valid C */
    if (is_float)
        snprintf(buf, len, "%.9g", (double)(float)x);
    else
        snprintf(buf, len, "%.17g", x);
    n = strlen(buf);
    if (strchr(buf, '.') == NULL && strchr(buf, 'e') == NULL && n + 2 < len) {
        buf[n++] = '.';
        buf[n++] = '0';
        buf[n] = '\0';
    }
    if (is_float && n + 1 < len) {
        buf[n++] = 'f';
        buf[n] = '\0';
    }
}

/* Writes a C string literal, escaping what C needs escaped. */
static void cstring(FILE *fp, const char *s)
{
    fputc('"', fp);
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\')
            fprintf(fp, "\\%c", ch);
        else if (ch < 0x20 || ch >= 0x7f)
            fprintf(fp, "\\%03o", ch);
        else
            fputc(ch, fp);
    }
    fputc('"', fp);
}

/* Text inside a block comment: no comment terminator, no newlines. */
static void comment_text(FILE *fp, const char *s)
{
    for (; *s; s++) {
        if (s[0] == '*' && s[1] == '/') {
            fputs("* /", fp);
            s++;
        } else if (*s == '\n' || *s == '\r') {
            fputc(' ', fp);
        } else {
            fputc(*s, fp);
        }
    }
}

static void doubles(FILE *fp, const char *type, const char *name, const double *v, size_t n,
                    int is_float)
{
    size_t i;
    char buf[40];
    fprintf(fp, "static const %s %s[%lu] = {", type, name, (unsigned long)n);
    for (i = 0; i < n; i++) {
        literal(buf, sizeof buf, v[i], is_float);
        fprintf(fp, "%s%s%s", i % 6 == 0 ? "\n    " : " ", buf, i + 1 < n ? "," : "");
    }
    fprintf(fp, "\n};\n");
}

static int uses_inf(const ctd_file *f)
{
    size_t k;
    int d;
    for (k = 0; k < ctd_file_count(f); k++) {
        const ctd_table *t = ctd_file_at(f, k);
        for (d = 0; d < ctd_table_rank(t); d++) {
            ctd_axis a = {0};
            ctd_table_axis(t, d, &a);
            if (isinf(a.nodes[a.n - 1]) || isinf(a.clamp_hi))
                return 1;
        }
    }
    return 0;
}

static int write_table(FILE *fp, const ctd_table *t, int is_float)
{
    char id[64], ID[64], an[64], AN[64], name[160];
    const char *ctype = is_float ? "float" : "double";
    int d, c, rank = ctd_table_rank(t), nch = ctd_table_nchannels(t);
    size_t k;
    ctd_axis ax[CTD_MAX_RANK] = {{0}};
    char buf[40];

    ident(id, sizeof id, ctd_table_id(t), 0);
    ident(ID, sizeof ID, ctd_table_id(t), 1);
    for (d = 0; d < rank; d++)
        ctd_table_axis(t, d, &ax[d]);

    fprintf(fp, "\n/* ---- table %s ", ctd_table_id(t));
    fprintf(fp, "----------------------------------------------------\n");
    fprintf(fp, " * axes (axis 0 varies slowest):");
    for (d = 0; d < rank; d++) {
        fprintf(fp, " %s", ax[d].name);
    }
    fprintf(fp, "; channels (fastest):");
    for (c = 0; c < nch; c++)
        fprintf(fp, " %s", ctd_table_channel(t, c));
    fprintf(fp, "\n * values[((i0 * N1 + i1) * N2 + ...) * NCHANNELS + channel],"
                " Nd = CTD_%s_N_<axis d>\n",
            ID);
    fprintf(fp, " * Lookups are multilinear in the warped coordinate w(x) of each axis:\n"
                " * linear w=x, log w=ln(x+a), reciprocal w=-1/(x+a), rational w=x/(x+a),\n"
                " * expinvpow w=exp(-x^(-1/a)), pow w=x^a, log1psq w=ln(1+(x/a)^2),\n"
                " * neglog w=-ln(a-x); clamp queries to\n"
                " * [clamp_lo, clamp_hi].\n");
    for (k = 0; k < ctd_table_meta_count(t); k++) {
        const char *key, *val;
        if (ctd_table_meta_at(t, k, &key, &val) != CTD_OK)
            continue;
        fprintf(fp, " * meta ");
        comment_text(fp, key);
        fprintf(fp, " = ");
        comment_text(fp, val);
        fprintf(fp, "\n");
    }
    fprintf(fp, " */\n");
    fprintf(fp, "#define CTD_%s_RANK %d\n#define CTD_%s_NCHANNELS %d\n", ID, rank, ID, nch);
    for (d = 0; d < rank; d++) {
        ident(AN, sizeof AN, ax[d].name, 1);
        fprintf(fp, "#define CTD_%s_N_%s %lu\n", ID, AN, (unsigned long)ax[d].n);
    }
    fprintf(fp, "#define CTD_%s_NVALUES %lu\n", ID, (unsigned long)ctd_table_value_count(t));

    fprintf(fp, "static const char *const ctd_%s_axis_names[%d] = {", id, rank);
    for (d = 0; d < rank; d++) {
        fprintf(fp, "%s", d ? ", " : "");
        cstring(fp, ax[d].name);
    }
    fprintf(fp, "};\nstatic const char *const ctd_%s_axis_units[%d] = {", id, rank);
    for (d = 0; d < rank; d++) {
        fprintf(fp, "%s", d ? ", " : "");
        cstring(fp, ax[d].unit);
    }
    fprintf(fp, "};\n/* warps: 0 linear, 1 log, 2 reciprocal, 3 rational, 4 expinvpow, 5 pow, 6 log1psq, 7 neglog */\n");
    fprintf(fp, "static const int ctd_%s_axis_warps[%d] = {", id, rank);
    for (d = 0; d < rank; d++)
        fprintf(fp, "%s%d", d ? ", " : "", ax[d].warp);
    fprintf(fp, "};\nstatic const double ctd_%s_axis_warp_a[%d] = {", id, rank);
    for (d = 0; d < rank; d++) {
        literal(buf, sizeof buf, ax[d].warp_a, 0);
        fprintf(fp, "%s%s", d ? ", " : "", buf);
    }
    fprintf(fp, "};\n/* interpolation order per axis: 1 linear, 3 cubic (spec 7) */\n");
    fprintf(fp, "static const int ctd_%s_axis_interp[%d] = {", id, rank);
    for (d = 0; d < rank; d++)
        fprintf(fp, "%s%d", d ? ", " : "", ax[d].interp == 3 ? 3 : 1);
    fprintf(fp, "};\nstatic const double ctd_%s_axis_clamp_lo[%d] = {", id, rank);
    for (d = 0; d < rank; d++) {
        literal(buf, sizeof buf, ax[d].clamp_lo, 0);
        fprintf(fp, "%s%s", d ? ", " : "", buf);
    }
    fprintf(fp, "};\nstatic const double ctd_%s_axis_clamp_hi[%d] = {", id, rank);
    for (d = 0; d < rank; d++) {
        literal(buf, sizeof buf, ax[d].clamp_hi, 0);
        fprintf(fp, "%s%s", d ? ", " : "", buf);
    }
    fprintf(fp, "};\nstatic const char *const ctd_%s_channels[%d] = {", id, nch);
    for (c = 0; c < nch; c++) {
        fprintf(fp, "%s", c ? ", " : "");
        cstring(fp, ctd_table_channel(t, c));
    }
    fprintf(fp, "};\n");
    for (d = 0; d < rank; d++) {
        ident(an, sizeof an, ax[d].name, 0);
        ident(AN, sizeof AN, ax[d].name, 1);
        snprintf(name, sizeof name, "ctd_%s_%s_nodes", id, an);
        doubles(fp, "double", name, ax[d].nodes, ax[d].n, 0);
        if (ax[d].rel_n > 0) {
            fprintf(fp,
                    "/* %s is relative: stored = absolute / f(axis %d), f piecewise linear\n"
                    " * through (rel_x, rel_y), constant beyond the end knots. */\n",
                    ax[d].name, ax[d].rel_axis);
            fprintf(fp, "#define CTD_%s_%s_REL_AXIS %d\n", ID, AN, ax[d].rel_axis);
            snprintf(name, sizeof name, "ctd_%s_%s_rel_x", id, an);
            doubles(fp, "double", name, ax[d].rel_x, ax[d].rel_n, 0);
            snprintf(name, sizeof name, "ctd_%s_%s_rel_y", id, an);
            doubles(fp, "double", name, ax[d].rel_y, ax[d].rel_n, 0);
        }
    }
    fprintf(fp, "/* ctd encodings the .ctd file stores the channels with (values below are\n"
                " * decoded channel values): ");
    for (c = 0; c < nch; c++)
        fprintf(fp, "%s%s", c ? ", " : "", ctdexp_encoding_name(ctd_table_encoding(t, c)));
    fprintf(fp, " */\n");
    snprintf(name, sizeof name, "ctd_%s_values", id);
    {
        double *x = ctdexp_channel_values(t);
        if (x == NULL)
            return -1;
        if (is_float)
            for (k = 0; k < ctd_table_value_count(t); k++)
                if (!(fabs(x[k]) <= 3.4028234663852886e38)) {
                    free(x);
                    return -2; /* would be an infinite float */
                }
        doubles(fp, ctype, name, x, ctd_table_value_count(t), is_float);
        free(x);
    }
    return 0;
}

int ctdexp_export_header(const ctd_file *f, const char *path, int dtype,
                         const char *command, char *err, size_t errlen)
{
    char *tmp = ctdexp_temp_name(path), guard[128];
    const char *slash = strrchr(path, '/'), *base = slash ? slash + 1 : path;
    FILE *fp;
    size_t k;
    int is_float = dtype != CTD_F64, bad;

    if (tmp == NULL) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    fp = fopen(tmp, "w");
    if (fp == NULL) {
        snprintf(err, errlen, "cannot create %s: %s", tmp, strerror(errno));
        free(tmp);
        return -1;
    }
    ident(guard, sizeof guard, base, 1);
    fprintf(fp, "/*\n * %s - GENERATED BY ctdgen %s.  DO NOT EDIT.\n", base, CTD_VERSION_STRING);
    fprintf(fp, " * Regenerate with: ");
    comment_text(fp, command ? command : "ctdgen");
    fprintf(fp, "\n *\n * Tables of the Holzschuch-Pacanowski 2017 two-scale reflectance model\n"
                " * (g1, renorm, conv), computed by libctd from their definitions.\n"
                " * Values are %s; axis nodes are double.  See docs/ctdgen.md.\n */\n",
            is_float ? "float" : "double");
    fprintf(fp, "#ifndef CTD_GENERATED_%s\n#define CTD_GENERATED_%s\n", guard, guard);
    if (uses_inf(f))
        fprintf(fp, "\n#include <math.h> /* HUGE_VAL: an axis runs to +infinity */\n");
    fprintf(fp, "\n#define CTD_GENERATED_COMMAND ");
    cstring(fp, command ? command : "ctdgen");
    fprintf(fp, "\n#define CTD_GENERATED_NTABLES %lu\n", (unsigned long)ctd_file_count(f));
    bad = 0;
    for (k = 0; k < ctd_file_count(f) && !bad; k++) {
        int r = write_table(fp, ctd_file_at(f, k), is_float);
        if (r == -2) {
            snprintf(err, errlen, "table %s has values beyond the float range (use --dtype f64)",
                     ctd_table_id(ctd_file_at(f, k)));
            fclose(fp);
            remove(tmp);
            free(tmp);
            return -1;
        }
        bad = r != 0;
    }
    fprintf(fp, "\n#endif /* CTD_GENERATED_%s */\n", guard);
    if (ferror(fp))
        bad = 1;
    if (fclose(fp) != 0)
        bad = 1;
    if (bad || rename(tmp, path) != 0) {
        snprintf(err, errlen, "cannot write %s: %s", path, strerror(errno));
        remove(tmp);
        free(tmp);
        return -1;
    }
    free(tmp);
    return 0;
}
