/*
 * export_hdf5.c - `ctdgen --format hdf5`.
 *
 * Layout (docs/ctdgen.md):
 *   /                      attributes writer, command, tables (ids, ordered)
 *   /<id>/                 one group per table, attributes:
 *                            id, axes (ordered axis names), channels (ordered
 *                            channel names), encodings (the ctd encoding each
 *                            channel is stored with in the .ctd file; values
 *                            here are decoded), dtype, layout, and every metadata
 *                            entry of the table as a string attribute named by
 *                            its key (provenance, method, error.*)
 *   /<id>/values           dataset of shape (n_axis0, ..., n_axisR-1, n_channels)
 *                            in the file's axis order, IEEE f32 or f64 little endian
 *   /<id>/axes/<name>      1-D f64 node positions, a dimension scale (H5DS) attached
 *                            to dimension d of values; attributes unit, warp,
 *                            warp_a, interp, clamp_lo, clamp_hi, and for a relative axis
 *                            relative_to, relative (the rule) and knots (a path)
 *   /<id>/knots/<name>/x,y the knots of a relative axis (f64 datasets)
 * The file is created with library version bounds (earliest, 1.8) so HDF5 1.8
 * readers open it, without object time stamps so the bytes depend only on the
 * tables, and is written to a temporary name and renamed.
 */
#include "exporters/export.h"

#include <stdlib.h>
#include <string.h>

#if defined(CTD_NO_HDF5)
const char *ctdexp_hdf5_missing(void)
{
    return "this ctdgen was built without HDF5 (install libhdf5 and rebuild for "
           "--format hdf5)";
}

/* Built without HDF5 (the Makefile found no libhdf5): say so. */
int ctdexp_export_hdf5(const ctd_file *f, const char *path, int dtype, const char *command,
                       char *err, size_t errlen)
{
    (void)f;
    (void)path;
    (void)dtype;
    (void)command;
    if (err != NULL && errlen > 0)
        snprintf(err, errlen, "%s", ctdexp_hdf5_missing());
    return -1;
}
#else
const char *ctdexp_hdf5_missing(void)
{
    return NULL;
}

#include <hdf5.h>
#include <hdf5_hl.h>

typedef struct h5ctx {
    char *err;
    size_t errlen;
    hid_t str; /* variable-length UTF-8 string type */
} h5ctx;

static int h5fail(h5ctx *c, const char *what, const char *name)
{
    if (c->err[0] == '\0')
        snprintf(c->err, c->errlen, "HDF5: %s failed%s%s", what, name ? " for " : "",
                 name ? name : "");
    return -1;
}

static int attr_str(h5ctx *c, hid_t obj, const char *name, const char *value)
{
    hid_t sp = H5Screate(H5S_SCALAR), at;
    int rc = 0;
    if (sp < 0)
        return h5fail(c, "H5Screate", name);
    at = H5Acreate2(obj, name, c->str, sp, H5P_DEFAULT, H5P_DEFAULT);
    if (at < 0 || H5Awrite(at, c->str, &value) < 0)
        rc = h5fail(c, "writing string attribute", name);
    if (at >= 0)
        H5Aclose(at);
    H5Sclose(sp);
    return rc;
}

static int attr_strv(h5ctx *c, hid_t obj, const char *name, const char *const *v, size_t n)
{
    hsize_t dim = (hsize_t)n;
    hid_t sp = H5Screate_simple(1, &dim, NULL), at;
    int rc = 0;
    if (sp < 0)
        return h5fail(c, "H5Screate_simple", name);
    at = H5Acreate2(obj, name, c->str, sp, H5P_DEFAULT, H5P_DEFAULT);
    if (at < 0 || H5Awrite(at, c->str, v) < 0)
        rc = h5fail(c, "writing string list attribute", name);
    if (at >= 0)
        H5Aclose(at);
    H5Sclose(sp);
    return rc;
}

static int attr_dbl(h5ctx *c, hid_t obj, const char *name, const double *v, size_t n)
{
    hsize_t dim = (hsize_t)n;
    hid_t sp = n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &dim, NULL), at;
    int rc = 0;
    if (sp < 0)
        return h5fail(c, "H5Screate", name);
    at = H5Acreate2(obj, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT);
    if (at < 0 || H5Awrite(at, H5T_NATIVE_DOUBLE, v) < 0)
        rc = h5fail(c, "writing attribute", name);
    if (at >= 0)
        H5Aclose(at);
    H5Sclose(sp);
    return rc;
}

static int dset_dbl(h5ctx *c, hid_t loc, const char *name, const double *v, size_t n,
                    hid_t dcpl)
{
    hsize_t dim = (hsize_t)n;
    hid_t sp = H5Screate_simple(1, &dim, NULL), ds;
    int rc = 0;
    if (sp < 0)
        return h5fail(c, "H5Screate_simple", name);
    ds = H5Dcreate2(loc, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (ds < 0 || H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v) < 0)
        rc = h5fail(c, "writing dataset", name);
    if (ds >= 0)
        H5Dclose(ds);
    H5Sclose(sp);
    return rc;
}

/* The knots of a relative axis: /<id>/knots/<axis>/x and .../y (datasets,
 * since they can exceed the 64 KiB an HDF5 1.8 attribute may hold). */
static int write_knots(h5ctx *c, hid_t g, hid_t gcpl, hid_t dcpl, const ctd_axis *a)
{
    hid_t gk, ga;
    int rc = -1;
    H5E_BEGIN_TRY { gk = H5Gopen2(g, "knots", H5P_DEFAULT); } H5E_END_TRY;
    if (gk < 0)
        gk = H5Gcreate2(g, "knots", H5P_DEFAULT, gcpl, H5P_DEFAULT);
    if (gk < 0)
        return h5fail(c, "creating group knots", a->name);
    ga = H5Gcreate2(gk, a->name, H5P_DEFAULT, gcpl, H5P_DEFAULT);
    if (ga < 0) {
        h5fail(c, "creating knots group", a->name);
    } else {
        rc = dset_dbl(c, ga, "x", a->rel_x, a->rel_n, dcpl);
        if (rc == 0)
            rc = dset_dbl(c, ga, "y", a->rel_y, a->rel_n, dcpl);
        H5Gclose(ga);
    }
    H5Gclose(gk);
    return rc;
}

static int reserved_attr(const char *key)
{
    static const char *const names[] = {"id", "axes", "channels", "encodings", "dtype",
                                        "layout", NULL};
    int i;
    for (i = 0; names[i] != NULL; i++)
        if (strcmp(key, names[i]) == 0)
            return 1;
    return 0;
}

static int write_table(h5ctx *c, hid_t file, const ctd_table *t, int dtype, hid_t gcpl,
                       hid_t dcpl)
{
    int rank = ctd_table_rank(t), nch = ctd_table_nchannels(t), d, rc = -1;
    hsize_t dims[CTD_MAX_RANK + 1];
    const char *axnames[CTD_MAX_RANK], *chnames[CTD_MAX_CHANNELS];
    ctd_axis ax[CTD_MAX_RANK] = {{0}};
    hid_t g = -1, ga = -1, sp = -1, vals = -1, scales[CTD_MAX_RANK];
    const char *encs[CTD_MAX_CHANNELS];
    double *x = NULL;
    size_t k;

    for (d = 0; d < CTD_MAX_RANK; d++)
        scales[d] = -1;
    for (d = 0; d < rank; d++) {
        ctd_table_axis(t, d, &ax[d]);
        axnames[d] = ax[d].name;
        dims[d] = (hsize_t)ax[d].n;
    }
    dims[rank] = (hsize_t)nch;
    for (d = 0; d < nch; d++) {
        chnames[d] = ctd_table_channel(t, d);
        encs[d] = ctdexp_encoding_name(ctd_table_encoding(t, d));
    }

    g = H5Gcreate2(file, ctd_table_id(t), H5P_DEFAULT, gcpl, H5P_DEFAULT);
    if (g < 0) {
        h5fail(c, "creating group", ctd_table_id(t));
        goto out;
    }
    if (attr_str(c, g, "id", ctd_table_id(t)) || attr_strv(c, g, "axes", axnames, (size_t)rank) ||
        attr_strv(c, g, "channels", chnames, (size_t)nch) ||
        attr_strv(c, g, "encodings", encs, (size_t)nch) ||
        attr_str(c, g, "dtype", dtype == CTD_F32 ? "f32" : "f64") ||
        attr_str(c, g, "layout",
                 "values[i_0, ..., i_{rank-1}, channel]; dimension d is axis d of attribute "
                 "'axes', its node positions are axes/<name> (attached as dimension scales)"))
        goto out;
    for (k = 0; k < ctd_table_meta_count(t); k++) {
        const char *key, *val;
        char name[300];
        if (ctd_table_meta_at(t, k, &key, &val) != CTD_OK)
            continue;
        snprintf(name, sizeof name, "%s%s", reserved_attr(key) ? "meta." : "", key);
        if (attr_str(c, g, name, val))
            goto out;
    }

    ga = H5Gcreate2(g, "axes", H5P_DEFAULT, gcpl, H5P_DEFAULT);
    if (ga < 0) {
        h5fail(c, "creating group axes", ctd_table_id(t));
        goto out;
    }
    for (d = 0; d < rank; d++) {
        hsize_t n = (hsize_t)ax[d].n;
        hid_t asp = H5Screate_simple(1, &n, NULL);
        double wa = ax[d].warp_a;
        if (asp < 0) {
            h5fail(c, "H5Screate_simple", ax[d].name);
            goto out;
        }
        scales[d] = H5Dcreate2(ga, ax[d].name, H5T_IEEE_F64LE, asp, H5P_DEFAULT, dcpl,
                               H5P_DEFAULT);
        H5Sclose(asp);
        if (scales[d] < 0 ||
            H5Dwrite(scales[d], H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                     ax[d].nodes) < 0) {
            h5fail(c, "writing axis", ax[d].name);
            goto out;
        }
        if (H5DSset_scale(scales[d], ax[d].name) < 0) {
            h5fail(c, "H5DSset_scale", ax[d].name);
            goto out;
        }
        if (attr_str(c, scales[d], "unit", ax[d].unit) ||
            attr_str(c, scales[d], "warp", ctdexp_warp_name(ax[d].warp)) ||
            attr_dbl(c, scales[d], "warp_a", &wa, 1) ||
            attr_str(c, scales[d], "interp", ax[d].interp == 3 ? "cubic" : "linear") ||
            attr_dbl(c, scales[d], "clamp_lo", &ax[d].clamp_lo, 1) ||
            attr_dbl(c, scales[d], "clamp_hi", &ax[d].clamp_hi, 1))
            goto out;
        if (ax[d].rel_n > 0) {
            char path[300];
            snprintf(path, sizeof path, "knots/%s", ax[d].name);
            if (attr_str(c, scales[d], "relative_to", ax[ax[d].rel_axis].name) ||
                attr_str(c, scales[d], "knots", path) ||
                attr_str(c, scales[d], "relative",
                         "stored node = absolute value / f(relative_to), f piecewise linear "
                         "through the knots (x, y) in the group named by attribute knots, "
                         "constant beyond the end knots") ||
                write_knots(c, g, gcpl, dcpl, &ax[d]) != 0)
                goto out;
        }
    }

    sp = H5Screate_simple(rank + 1, dims, NULL);
    if (sp < 0) {
        h5fail(c, "H5Screate_simple", "values");
        goto out;
    }
    vals = H5Dcreate2(g, "values", dtype == CTD_F32 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE, sp,
                      H5P_DEFAULT, dcpl, H5P_DEFAULT);
    x = ctdexp_channel_values(t); /* decoded channel values */
    if (vals < 0 || x == NULL ||
        H5Dwrite(vals, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, x) < 0) {
        h5fail(c, "writing values", ctd_table_id(t));
        goto out;
    }
    for (d = 0; d < rank; d++)
        if (H5DSattach_scale(vals, scales[d], (unsigned)d) < 0) {
            h5fail(c, "H5DSattach_scale", ax[d].name);
            goto out;
        }
    rc = 0;
out:
    free(x);
    if (vals >= 0)
        H5Dclose(vals);
    if (sp >= 0)
        H5Sclose(sp);
    for (d = 0; d < CTD_MAX_RANK; d++)
        if (scales[d] >= 0)
            H5Dclose(scales[d]);
    if (ga >= 0)
        H5Gclose(ga);
    if (g >= 0)
        H5Gclose(g);
    return rc;
}

int ctdexp_export_hdf5(const ctd_file *f, const char *path, int dtype,
                       const char *command, char *err, size_t errlen)
{
    h5ctx c;
    hid_t fapl = -1, fcpl = -1, gcpl = -1, dcpl = -1, file = -1, root = -1;
    char *tmp = ctdexp_temp_name(path);
    const char *ids[64];
    size_t k, n = ctd_file_count(f);
    int rc = -1;

    err[0] = '\0';
    c.err = err;
    c.errlen = errlen;
    c.str = -1;
    if (tmp == NULL) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    if (n > 64) {
        snprintf(err, errlen, "more than 64 tables");
        free(tmp);
        return -1;
    }
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL); /* errors are reported, not printed */
    c.str = H5Tcopy(H5T_C_S1);
    if (c.str < 0 || H5Tset_size(c.str, H5T_VARIABLE) < 0 ||
        H5Tset_cset(c.str, H5T_CSET_UTF8) < 0) {
        h5fail(&c, "string type", NULL);
        goto out;
    }
    fapl = H5Pcreate(H5P_FILE_ACCESS);
    fcpl = H5Pcreate(H5P_FILE_CREATE);
    gcpl = H5Pcreate(H5P_GROUP_CREATE);
    dcpl = H5Pcreate(H5P_DATASET_CREATE);
    if (fapl < 0 || fcpl < 0 || gcpl < 0 || dcpl < 0 ||
        H5Pset_libver_bounds(fapl, H5F_LIBVER_EARLIEST, H5F_LIBVER_V18) < 0 ||
        H5Pset_obj_track_times(gcpl, 0) < 0 || H5Pset_obj_track_times(dcpl, 0) < 0) {
        h5fail(&c, "property lists", NULL);
        goto out;
    }
    file = H5Fcreate(tmp, H5F_ACC_TRUNC, fcpl, fapl);
    if (file < 0) {
        snprintf(err, errlen, "cannot create %s", tmp);
        goto out;
    }
    root = H5Gopen2(file, "/", H5P_DEFAULT);
    for (k = 0; k < n; k++)
        ids[k] = ctd_table_id(ctd_file_at(f, k));
    if (root < 0 || attr_str(&c, root, "writer", "ctdgen " CTD_VERSION_STRING) ||
        attr_str(&c, root, "command", command ? command : "ctdgen") ||
        attr_strv(&c, root, "tables", ids, n))
        goto out;
    for (k = 0; k < n; k++)
        if (write_table(&c, file, ctd_file_at(f, k), dtype == CTD_F32 ? CTD_F32 : CTD_F64, gcpl,
                        dcpl) != 0)
            goto out;
    rc = 0;
out:
    if (root >= 0)
        H5Gclose(root);
    if (file >= 0 && H5Fclose(file) < 0 && rc == 0)
        rc = h5fail(&c, "closing the file", NULL);
    if (dcpl >= 0)
        H5Pclose(dcpl);
    if (gcpl >= 0)
        H5Pclose(gcpl);
    if (fcpl >= 0)
        H5Pclose(fcpl);
    if (fapl >= 0)
        H5Pclose(fapl);
    if (c.str >= 0)
        H5Tclose(c.str);
    if (rc == 0 && rename(tmp, path) != 0) {
        snprintf(err, errlen, "cannot rename %s to %s", tmp, path);
        rc = -1;
    }
    if (rc != 0)
        remove(tmp);
    free(tmp);
    return rc;
}

#endif /* CTD_NO_HDF5 */
