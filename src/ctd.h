/*
 * ctd.h - the public interface of libctd.
 *
 * libctd reads, validates, writes and evaluates the tables of the two-scale
 * reflectance model of Holzschuch and Pacanowski (SIGGRAPH 2017): g1 (Smith
 * masking of the exponential power distribution), renorm (sigma_rel^2 /
 * sigma_s^2 of the K-correlation spectrum) and conv (the fitted spherical
 * convolution of the diffraction lobe with the NDF).  It also generates them
 * from their definitions and exposes the direct evaluators they are built on.
 * The file format is specified in spec/ctd-format.md.
 *
 * Conventions
 *  - Every fallible function returns an int status: CTD_OK (0) or one of the
 *    negative ctd_status codes, which are pinned and never renumbered.
 *    Results come back through out-parameters, which are left untouched (or,
 *    for numeric outputs, set to 0) on error.  ctd_strerror() names a code.
 *  - Functions that free accept NULL.
 *  - Nothing returned is ever NaN or Inf.  Out-of-range coordinates are
 *    clamped to the table's range and reported through a bit mask (bit i set
 *    when coordinate i was clamped), never silently extrapolated.
 *  - Thread safety: a loaded or finished table is immutable; every const
 *    function on it (lookups, accessors) may run from any number of threads
 *    at once, allocates nothing and takes no locks.  The direct evaluators
 *    are pure and likewise thread safe.  A ctd_file or ctd_table being built
 *    or loaded must not be shared until that call returns.
 *  - Units: wavelengths, heights and lengths in micrometres; b is always
 *    passed as b / lambda (dimensionless).
 */
#ifndef CTD_H
#define CTD_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Every function of this header is marked CTD_API: the shared library
 * exports these and nothing else (it is built with -fvisibility=hidden). */
#ifndef CTD_API
#if defined(__GNUC__) && __GNUC__ >= 4
#define CTD_API __attribute__((visibility("default")))
#else
#define CTD_API
#endif
#endif

#define CTD_VERSION_MAJOR 0
#define CTD_VERSION_MINOR 6
#define CTD_VERSION_PATCH 0
#define CTD_VERSION_STRING "0.6.0"
/* One number that orders versions: major * 10000 + minor * 100 + patch. */
#define CTD_VERSION_NUMBER (CTD_VERSION_MAJOR * 10000 + CTD_VERSION_MINOR * 100 + CTD_VERSION_PATCH)

/* Format version (spec/ctd-format.md): the newest this library reads and
 * writes.  A file is written with the lowest minor its features need (1.0;
 * 1.1 when some axis is cubic; 1.2 when some table has rank 5), so older
 * readers keep reading it. */
#define CTD_FORMAT_MAJOR 1
#define CTD_FORMAT_MINOR 2

/* Pinned status codes.  New codes are only ever appended. */
enum ctd_status {
    CTD_OK = 0,
    CTD_E_INVAL = -1,       /* bad argument: NULL, NaN, p <= 0, wrong id ... */
    CTD_E_NOMEM = -2,       /* allocation failed */
    CTD_E_IO = -3,          /* open/read/write/rename failed */
    CTD_E_TRUNCATED = -4,   /* file or buffer ends inside a structure */
    CTD_E_MAGIC = -5,       /* not a ctd file (or mangled by text-mode transfer) */
    CTD_E_VERSION = -6,     /* major version this reader does not know */
    CTD_E_CRC = -7,         /* a CRC-32 does not match */
    CTD_E_FORMAT = -8,      /* malformed structure: bad size, offset, enum, string */
    CTD_E_LIMIT = -9,       /* exceeds a caller-set or built-in limit */
    CTD_E_NODES = -10,      /* axis nodes not finite or not strictly increasing */
    CTD_E_NOTFOUND = -11,   /* no table / channel / metadata key of that name */
    CTD_E_DOMAIN = -12,     /* argument outside the function's mathematical domain */
    CTD_E_UNSUPPORTED = -13,/* valid request this build cannot honour */
    CTD_E_NOCONV = -14,     /* a numerical method failed to reach its tolerance */
    CTD_E_VALUE = -15       /* payload holds NaN/Inf (rejected on load) */
};

/* Returns a static, human-readable name for a status code; never NULL. */
CTD_API const char *ctd_strerror(int status);

/* Library version string, e.g. "0.6.0", and CTD_VERSION_NUMBER of the
 * library linked at run time (compare with the header's to detect a
 * mismatch). */
CTD_API const char *ctd_version(void);
CTD_API unsigned ctd_version_number(void);

/* ------------------------------------------------------------------ */
/* Tables                                                              */
/* ------------------------------------------------------------------ */

/* Element types of a stored payload.  In memory an f32 table's values are
 * float once they are those of a file (loaded or generated), double while
 * a caller fills them; lookups always compute in double. */
enum ctd_dtype { CTD_F32 = 1, CTD_F64 = 2 };

/* Axis warps: the interpolation coordinate w(x) in which lookups are
 * multilinear.  Parameter a is the warp's only parameter (see the spec). */
enum ctd_warp {
    CTD_WARP_LINEAR = 0,     /* w = x                                        */
    CTD_WARP_LOG = 1,        /* w = ln(x + a),        x + a > 0              */
    CTD_WARP_RECIPROCAL = 2, /* w = -1 / (x + a),     x + a > 0              */
    CTD_WARP_RATIONAL = 3,   /* w = x / (x + a),      a > 0, x >= 0, w(inf)=1 */
    CTD_WARP_EXPINVPOW = 4,  /* w = exp(-x^(-1/a)),   a > 0, x >= 0, w(0)=0, w(inf)=1 */
    CTD_WARP_POW = 5,        /* w = x^a,              a > 0, x >= 0           */
    CTD_WARP_LOG1PSQ = 6,    /* w = ln(1 + (x/a)^2),  a > 0, x >= 0           */
    CTD_WARP_NEGLOG = 7      /* w = -ln(a - x),       x < a (dense near a)    */
};

/* Channel encodings: how a stored value v relates to the channel value x.
 * Lookups interpolate v multilinearly and return x = decode(v), so a
 * quantity that is far from multilinear (a saturating 1 - e^-y, or a value
 * spanning decades) can be stored in a form that interpolates well.  At the
 * nodes the decoded values are exact. */
enum ctd_encoding {
    CTD_ENC_IDENTITY = 0, /* x = v                                   */
    CTD_ENC_LOG1M = 1,    /* x = 1 - exp(-v),  v = -ln(1 - x), x < 1  */
    CTD_ENC_LOG = 2       /* x = exp(v),       v = ln x,       x > 0  */
};

/* Tables have rank 1..CTD_MAX_RANK (rank 5 from format 1.2). */
#define CTD_MAX_RANK 5
#define CTD_MAX_CHANNELS 16

/* Description of one axis, used to create a table and returned by
 * ctd_table_axis().  Strings and arrays returned by ctd_table_axis() are
 * owned by the table and live as long as it does. */
typedef struct ctd_axis {
    size_t size;          /* sizeof(ctd_axis), so the struct can grow; 0
                             means the layout of version 0.1 (this one).
                             ctd_table_create takes the stride of its axes
                             array from axes[0].size; ctd_table_axis fills
                             at most size bytes (0: the 0.1 layout) and
                             sets size to what it filled.                  */
    const char *name;     /* e.g. "p", "t", "sin_theta", "beta_rel"        */
    const char *unit;     /* e.g. "1", "um"                                */
    int warp;             /* enum ctd_warp                                  */
    double warp_a;        /* the warp parameter (0 for linear)             */
    size_t n;             /* node count, >= 1                               */
    const double *nodes;  /* n physical positions, strictly increasing; the
                             last may be +inf only if the warp maps inf to a
                             finite value (rational, expinvpow)            */
    double clamp_lo;      /* queries are clamped to [clamp_lo, clamp_hi],  */
    double clamp_hi;      /* a sub-range of [nodes[0], nodes[n-1]]; on
                             creation NaN, or both 0, means the node range  */
    /* Relative axis: when rel_n > 0 the stored coordinate is
     * x / f(coordinate of axis rel_axis), f piecewise linear through the
     * knots (rel_x[j], rel_y[j]) (rel_x strictly increasing, rel_y > 0,
     * constant beyond the end knots).  Lookups take the absolute value. */
    int rel_axis;
    size_t rel_n;
    const double *rel_x;
    const double *rel_y;
    /* Interpolation order along this axis (format 1.1): 0 or 1 = linear
     * in the warped coordinate, 3 = cubic (spec/ctd-format.md). */
    int interp;
} ctd_axis;

typedef struct ctd_table ctd_table;

/* Creates an empty table (values all 0) with the given id, element type on
 * disk, axes and channel names.  Copies everything it is given.  The caller
 * owns *out and frees it with ctd_table_free() unless it is handed to
 * ctd_file_add().  On a bad description returns CTD_E_INVAL (NULL or
 * malformed names), CTD_E_FORMAT (dtype, rank, channel count, warp, clamp or
 * relative-axis fields out of range: the codes a reader gives for the same
 * faults in a file), CTD_E_NODES (nodes or knots) or CTD_E_LIMIT (size). */
CTD_API int ctd_table_create(ctd_table **out, const char *id, int dtype,
                     int rank, const ctd_axis *axes,
                     int nchannels, const char *const *channels);
CTD_API void ctd_table_free(ctd_table *t);

/* Sets the encoding of channel ch (default CTD_ENC_IDENTITY).  The values
 * array then holds encoded values v; use ctd_encode_value() to fill it. */
CTD_API int ctd_table_set_encoding(ctd_table *t, int ch, int encoding);
CTD_API int ctd_table_encoding(const ctd_table *t, int ch); /* <0 on a bad argument */
/* v for a channel value x under an encoding; CTD_E_DOMAIN when x is outside
 * the encoding's domain (x >= 1 for LOG1M is stored as the largest v whose
 * decoding rounds to 1, x <= 0 for LOG is a domain error). */
CTD_API int ctd_encode_value(int encoding, double x, double *v);

/* Values in row-major order: axis 0 slowest, channel fastest, i.e. index
 * ((i0 * n1 + i1) * n2 + i2 ...) * nchannels + ch.  Mutable access is for
 * generators, before the table is shared.  These are the stored (encoded)
 * values; they equal the channel values for CTD_ENC_IDENTITY.
 * ctd_table_values() and ctd_table_values_const() return the values held
 * as double: every table made by ctd_table_create() and every f64 table;
 * NULL for an f32 table held as float (read from a file, or made by
 * ctd_generate()), whose values ctd_table_values_copy() reads. */
CTD_API double *ctd_table_values(ctd_table *t);
CTD_API const double *ctd_table_values_const(const ctd_table *t);
CTD_API size_t ctd_table_value_count(const ctd_table *t); /* nodes product * channels */
/* Copies values first .. first + count - 1 into out as double (exact),
 * however the table holds them.  CTD_E_INVAL for a NULL table, a range
 * beyond the values, or out NULL with count > 0.  Thread safe. */
CTD_API int ctd_table_values_copy(const ctd_table *t, size_t first, size_t count, double *out);

CTD_API const char *ctd_table_id(const ctd_table *t);
CTD_API int ctd_table_dtype(const ctd_table *t);
CTD_API int ctd_table_rank(const ctd_table *t);
CTD_API int ctd_table_nchannels(const ctd_table *t);
CTD_API const char *ctd_table_channel(const ctd_table *t, int i); /* NULL if out of range */
CTD_API int ctd_table_channel_index(const ctd_table *t, const char *name); /* <0: CTD_E_NOTFOUND */
/* Fills *axis with the description of axis i (pointers owned by the table). */
CTD_API int ctd_table_axis(const ctd_table *t, int i, ctd_axis *axis);

/* Metadata: UTF-8 key/value strings, kept sorted by key (bytewise).  Setting
 * an existing key replaces its value. */
CTD_API int ctd_table_meta_set(ctd_table *t, const char *key, const char *value);
CTD_API const char *ctd_table_meta_get(const ctd_table *t, const char *key); /* NULL if absent */
CTD_API size_t ctd_table_meta_count(const ctd_table *t);
CTD_API int ctd_table_meta_at(const ctd_table *t, size_t i, const char **key, const char **value);

/* Multilinear lookup of all channels at one point.  coords[rank] are the
 * physical (absolute) coordinates in axis order; out[nchannels] receives the
 * values.  *clamped (may be NULL) gets bit i set when coordinate i was
 * outside its clamp range.  NaN coordinates give CTD_E_INVAL with out zeroed.
 * No allocation, no locks. */
CTD_API int ctd_table_eval(const ctd_table *t, const double *coords, double *out,
                   unsigned *clamped);

/* Batch lookup: coords is n x rank row-major, out is n x nchannels,
 * clamped (may be NULL) has n entries.  Points with NaN coordinates give
 * zeros and the flag bit CTD_CLAMP_INVALID; the call then returns
 * CTD_E_INVAL after processing every point. */
#define CTD_CLAMP_INVALID 0x80000000u
CTD_API int ctd_table_eval_batch(const ctd_table *t, size_t n, const double *coords,
                         double *out, unsigned *clamped);

/* The same with the coordinates as columns: cols[d] points to n contiguous
 * values of axis d (what numpy callers hold without a copy).  out is
 * n x nchannels row-major, clamped (may be NULL) has n entries; statuses as
 * ctd_table_eval_batch. */
CTD_API int ctd_table_eval_columns(const ctd_table *t, size_t n, const double *const *cols,
                           double *out, unsigned *clamped);

/* ------------------------------------------------------------------ */
/* Files: a set of tables with distinct ids                            */
/* ------------------------------------------------------------------ */

typedef struct ctd_file ctd_file;

/* Limits a reader enforces before allocating.  Zero fields mean default. */
typedef struct ctd_limits {
    size_t size;            /* sizeof(ctd_limits), so the struct can grow */
    uint64_t max_file_bytes;   /* default 4 GiB                           */
    uint32_t max_tables;       /* default 64                              */
    uint64_t max_values;       /* per table, default 2^31                 */
    uint32_t max_meta;         /* per table, default 4096 entries         */
} ctd_limits;

/* Returns a new empty file handle, or NULL when out of memory. */
CTD_API ctd_file *ctd_file_new(void);
CTD_API void ctd_file_free(ctd_file *f);
/* Limits for the next read on this handle (copied). */
CTD_API int ctd_file_set_limits(ctd_file *f, const ctd_limits *lim);

/* Reads and validates a whole file (everything is checked before any table
 * becomes visible).  On error the handle holds no tables and
 * ctd_file_detail() says which structure, field and byte offset failed. */
CTD_API int ctd_file_read(ctd_file *f, const char *path);
CTD_API int ctd_file_read_mem(ctd_file *f, const void *buf, size_t len);
/* Detail of the last error on this handle ("" if none); owned by f. */
CTD_API const char *ctd_file_detail(const ctd_file *f);

CTD_API size_t ctd_file_count(const ctd_file *f);
CTD_API const ctd_table *ctd_file_at(const ctd_file *f, size_t i);
CTD_API const ctd_table *ctd_file_get(const ctd_file *f, const char *id); /* NULL if absent */

/* Adds a table (the file takes ownership, also on failure).  A table with
 * the same id is replaced. */
CTD_API int ctd_file_add(ctd_file *f, ctd_table *t);

/* Serialises to deterministic bytes.  *buf is malloc'd; caller frees it. */
CTD_API int ctd_file_encode(const ctd_file *f, void **buf, size_t *len);
/* Writes to path through a temporary file in the same directory and an
 * atomic rename, so a failure never leaves a partial file at path.  The
 * file gets mode 0666 less the process's umask, like a plain create.  On
 * failure detail (may be NULL; detail_size bytes, always terminated)
 * receives one sentence naming the path, the step that failed and the
 * system's reason ("out.ctd: cannot create a file in directory 'dir': No
 * such file or directory").  Thread safe: several threads may write files
 * (also the same ctd_file) at once. */
CTD_API int ctd_file_write(const ctd_file *f, const char *path, char *detail, size_t detail_size);
/* Whether ctd_file_write (or any writer that creates its file beside path)
 * could create a file at path: its directory exists, is a directory and
 * this process may create files in it.  CTD_OK, or CTD_E_IO with one
 * sentence in detail (as ctd_file_write's).  Nothing is created: a cheap
 * check before work whose result is to be written. */
CTD_API int ctd_file_check_dir(const char *path, char *detail, size_t detail_size);

/* ------------------------------------------------------------------ */
/* Direct evaluators (physics; docs/physics.md)                        */
/* ------------------------------------------------------------------ */

/* EPD normalisation N(p) = p / (pi Gamma(1/p)), computed in logs; p > 0
 * finite, CTD_E_DOMAIN below p ~ 0.0033 where N would be subnormal. */
CTD_API int ctd_epd_norm(double p, double *out);
/* ln N(p), finite for p > ~1e-306. */
CTD_API int ctd_epd_log_norm(double p, double *out);

/* Smith Lambda and G1 of the EPD at t = beta tan(theta) >= 0, shape p in
 * [0.05, 5] (else CTD_E_DOMAIN).  Relative error <= 1e-12 where Lambda is a
 * normal double (Lambda < DBL_MIN returns 0).  t = +inf: ctd_g1_direct
 * gives 0, ctd_g1_lambda gives CTD_E_DOMAIN with out 0, as for finite t
 * with Lambda > DBL_MAX.  NaN or negative t, p <= 0 or NaN: CTD_E_INVAL. */
CTD_API int ctd_g1_lambda(double t, double p, double *out);
CTD_API int ctd_g1_direct(double t, double p, double *out);

/* T = sigma_rel^2 / sigma_s^2 at sin_theta in [0,1], b_over_lambda > 0,
 * c > 1.  tol is the target relative error (0 means 1e-12). */
CTD_API int ctd_sigma_rel2(double sin_theta, double b_over_lambda, double c,
                   double tol, double *out);

/* The exact convolution C(theta_h) = (S*D)(theta_h) of docs/physics.md 4 (D
 * without N(p)/beta^2), relative error <= 1e-8. */
CTD_API int ctd_conv_direct(double theta_h, double p, double beta, double c,
                    double u, double *out);

/* Fit of C(theta_h) ~ scale (1 + 4 uprime^2 sin^2 theta_h)^(-(c+1)/2).
 * method: "exact" (unweighted least squares; default when NULL), "energy"
 * (the fit of the default tables: the lobe's integral equals C's, shape by
 * least squares in ln C where C > 1e-3 of its peak; docs/conv.md) or "hp17".
 * resid (may be NULL) is the maximum absolute misfit over theta_h divided by
 * the peak of C. */
CTD_API int ctd_conv_fit(double p, double beta, double c, double u, const char *method,
                 double *scale, double *uprime, double *resid);

/* ------------------------------------------------------------------ */
/* Typed lookups: one table, named arguments                           */
/* ------------------------------------------------------------------ */

/* Runtime lookups (table only; what an engine links).  Out-of-range
 * arguments are clamped to the table and reported in *clamped (bit i:
 * argument i, in the order of the signature).  CTD_E_INVAL for a NULL
 * table or out, or a table that is not of the kind (id and rank);
 * CTD_E_NOTFOUND when it lacks a channel the lookup returns. */

/* Table "g1": G1 at (p, t = beta tan theta).  */
CTD_API int ctd_g1_lookup(const ctd_table *g1, double p, double t, double *out,
                  unsigned *clamped);
/* Table "renorm": T at (sin_theta, b/lambda, c). */
CTD_API int ctd_renorm_lookup(const ctd_table *renorm, double sin_theta,
                      double b_over_lambda, double c, double *out,
                      unsigned *clamped);
/* Table "conv": out[0] = scale, out[1] = uprime (out[2] = fit residual when
 * the table has that channel, else 0) at absolute (p, beta, c, u); relative
 * beta axes and HP17's u clamp are handled by the table's axis records. */
CTD_API int ctd_conv_lookup(const ctd_table *conv, double p, double beta, double c,
                    double u, double out[3], unsigned *clamped);
/* Table "lobe" (rank 5: p, beta, c, u, q; format 1.2): the diffraction lobe
 * itself, *out = N(p)/beta^2 C(theta_h) (the convolution of docs/physics.md 4
 * with the normalised NDF) at absolute (p, beta, c, u) and theta_h in
 * [0, pi/2] (clamp bit 4).  The table stores ln of it at nodes of the mesh
 * coordinate q = ctd_lobe_q(p, beta, c, u, theta_h) in [0, 1], a closed form
 * (docs/conv.md); the lookup computes q at the clamped (p, beta, c, u) and
 * interpolates in all five (the table's cubic rule, written out for the
 * generator's layout: about 10,000 instructions, docs/lobe.md).  Where the
 * lobe is below 1e-9 of its peak it reads that floor.  CTD_E_INVAL for a
 * table that is not a lobe table, CTD_E_NOTFOUND when it lacks channel
 * "ln_lobe". */
CTD_API int ctd_lobe_lookup(const ctd_table *lobe, double p, double beta, double c,
                    double u, double theta_h, double *out, unsigned *clamped);
/* The lobe table's mesh coordinate q in [0, 1] of theta_h in [0, pi/2] at
 * (p > 0, beta > 0, c > 1, u >= 0), for readers that interpolate the table
 * themselves (GPU textures); CTD_E_DOMAIN outside those ranges (q = 0). */
CTD_API int ctd_lobe_q(double p, double beta, double c, double u, double theta_h,
                    double *q);

/* The same with flags (physics layer: linking these pulls in the direct
 * evaluators).  With CTD_FALLBACK_DIRECT, a query outside the table's range
 * is answered by the direct evaluator instead of the clamped table value
 * (the clamp bits are still reported).  Without it they equal the lookups
 * above. */
#define CTD_FALLBACK_DIRECT 1u

CTD_API int ctd_g1_eval(const ctd_table *g1, double p, double t, unsigned flags,
                double *out, unsigned *clamped);
CTD_API int ctd_renorm_eval(const ctd_table *renorm, double sin_theta,
                    double b_over_lambda, double c, unsigned flags,
                    double *out, unsigned *clamped);
CTD_API int ctd_conv_eval(const ctd_table *conv, double p, double beta, double c,
                  double u, unsigned flags, double out[3], unsigned *clamped);

/* The direct evaluators as a table of functions, for the runtime parts
 * (the BRDF) that answer from them when asked to: the runtime never calls
 * them unless it is handed this table, so an engine that only uses tables
 * does not link them.  ctd_direct_evaluators() (physics layer) returns
 * libctd's, a static object valid for the life of the process. */
typedef struct ctd_direct {
    size_t size; /* sizeof(ctd_direct) */
    int (*g1_direct)(double t, double p, double *out);
    int (*g1_lambda)(double t, double p, double *out);
    int (*sigma_rel2)(double sin_theta, double b_over_lambda, double c,
                      double tol, double *out);
    int (*conv_direct)(double theta_h, double p, double beta, double c,
                       double u, double *out);
    int (*conv_fit)(double p, double beta, double c, double u,
                    const char *method, double *scale, double *uprime,
                    double *resid);
} ctd_direct;
CTD_API const ctd_direct *ctd_direct_evaluators(void);

/* BEGIN BRDF (owned by src/runtime/brdf.c) */
/* ------------------------------------------------------------------ */
/* The two-scale BRDF (docs/physics.md section 1)                      */
/* ------------------------------------------------------------------ */

/* Lobes of the model; ctd_brdf_eval sums the selected ones. */
#define CTD_LOBE_SPECULAR   1u  /* A_spec * Cook-Torrance lobe of the EPD        */
#define CTD_LOBE_DIFFRACTION 2u /* (1 - A_spec) * convolved diffraction lobe     */
#define CTD_LOBE_DIFFUSE    4u  /* plastic base: albedo/pi (1-F(i)) (1-F(o))     */
#define CTD_LOBE_ALL        7u

/* Bits of *clamped reported by the BRDF evaluators: which tables clamped. */
#define CTD_BRDF_G1     1u
#define CTD_BRDF_RENORM 2u
#define CTD_BRDF_CONV   4u

/* A material.  Lengths in micrometres.  Conductors: eta + i k per
 * wavelength, albedo 0.  Plastics: real eta (k = 0) and a diffuse albedo.
 * The spectral arrays, when not NULL, hold one value per wavelength of the
 * call and override the scalar beside them.  Set size = sizeof(ctd_material)
 * (zero-initialise the struct first, so fields added later default to 0). */
typedef struct ctd_material {
    size_t size;
    double beta;     /* EPD roughness, > 0                                  */
    double p;        /* EPD shape, > 0 (1 = Beckmann); tables cover [0.05, 5] */
    double sigma_s;  /* rms height of the small scale, >= 0; 0 = no diffraction */
    double b;        /* correlation length, > 0 when sigma_s > 0            */
    double c;        /* K-correlation exponent, > 1 when sigma_s > 0        */
    double eta;      /* real part of the index of refraction, > 0           */
    double k;        /* imaginary part (extinction), >= 0                   */
    double albedo;   /* diffuse albedo in [0, 1] of a plastic's base        */
    const double *eta_wl, *k_wl, *albedo_wl; /* optional, n_wavelengths each */
    double q_scale;  /* Q = q_scale * F(cos theta_d); 0 means 1, which makes
                        the diffraction lobe carry the (1 - A_spec) F G the
                        specular lobe loses.  docs/physics.md's literal Q = 2F is
                        q_scale = 2.                                         */
} ctd_material;

/* The tables a BRDF evaluation uses.  A lobe that needs a table that is
 * NULL is an error (CTD_E_NOTFOUND) unless `direct` is given: then that
 * term is computed by the direct evaluators (exact but 10^4-10^5 times
 * slower: ctd_conv_direct takes 15-40 ms).  flags: CTD_FALLBACK_DIRECT
 * (needs `direct`) answers lookups that clamp from the direct evaluators.
 * Passing NULL for the whole struct means no tables and no direct
 * evaluators.  For direct evaluation only: {sizeof t, NULL, NULL, NULL, 0,
 * ctd_direct_evaluators()}. */
typedef struct ctd_brdf_tables {
    size_t size;                 /* sizeof(ctd_brdf_tables) */
    const ctd_table *g1, *renorm, *conv;
    unsigned flags;
    const ctd_direct *direct;    /* NULL: tables only */
    /* Optional table "lobe" (ctd_lobe_lookup): when given, the diffraction
     * lobe's value is the tabulated convolution instead of conv's fitted
     * form (conv is still needed: sampling proposes from its fit). */
    const ctd_table *lobe;
} ctd_brdf_tables;

/* Checks a material for n_wavelengths wavelengths (CTD_E_INVAL if a field
 * is NaN or out of its domain, or size is wrong). */
CTD_API int ctd_material_check(const ctd_material *m, size_t n_wavelengths);
/* What ctd_material_check rejects, as a static sentence naming the first
 * offending field and its domain ("beta must be finite and > 0"), or NULL
 * when it accepts the material.  Thread safe; the string is never freed. */
CTD_API const char *ctd_material_problem(const ctd_material *m, size_t n_wavelengths);

/* Evaluates rho(wi, wo) (1/sr) at n_wavelengths wavelengths (um, > 0):
 * out[n_wavelengths] receives the sum of the lobes selected by `lobes`.
 * wi (towards the light) and wo (towards the viewer) are directions in the
 * local frame (normal = +z); they are normalised here, so any non-zero
 * finite vectors do.  A direction at or below the horizon gives 0.  Only the
 * tables the material needs are looked up (none for diffraction when
 * sigma_s == 0).  clamped (may be NULL) gets CTD_BRDF_* bits for tables
 * whose lookup was clamped.  Thread safe, allocates nothing; out is finite.
 * Returns CTD_E_INVAL (out zeroed) for bad arguments, or the status of a
 * failed lookup / direct evaluation. */
CTD_API int ctd_brdf_eval(const ctd_brdf_tables *tables, const ctd_material *m,
                  const double wi[3], const double wo[3],
                  size_t n_wavelengths, const double *wavelengths_um,
                  unsigned lobes, double *out, unsigned *clamped);

/* Batch form: wi and wo are n x 3 row-major, out is n x n_wavelengths,
 * clamped (may be NULL) has n entries.  Every point is evaluated; a point
 * that fails gets zeros and the call returns the first failure.  It builds
 * a ctd_brdf_plan for the call (so its values equal ctd_brdf_eval's to
 * rounding, see below), and when that allocation fails evaluates point by
 * point as ctd_brdf_eval does; it never returns CTD_E_NOMEM. */
CTD_API int ctd_brdf_eval_batch(const ctd_brdf_tables *tables, const ctd_material *m,
                        size_t n, const double *wi, const double *wo,
                        size_t n_wavelengths, const double *wavelengths_um,
                        unsigned lobes, double *out, unsigned *clamped);

/* A plan: everything ctd_brdf_eval derives from (tables, material,
 * wavelengths, lobes) alone, computed once.  Besides the per-material and
 * per-wavelength constants it holds, for each table a lobe uses, the
 * one-dimensional slice of the table at the material's fixed coordinates
 * (g1 along t at p; renorm along sin_theta at each b/lambda and c; conv
 * along u at p, beta, c), so that a lookup costs one cell search and one
 * interpolation over 2 (linear) or 4 (cubic) nodes; tables with cubic axes
 * keep their stencil limiter (spec 7.2).  Values equal ctd_brdf_eval's to
 * rounding (the same sums taken in another order); layouts a slice cannot
 * reproduce, and lookups clamped under CTD_FALLBACK_DIRECT, go through the
 * typed lookups as in ctd_brdf_eval.  The plan copies the material's
 * spectral arrays and the wavelengths, but refers to the tables, which must
 * outlive it.  Creation allocates (O(nodes of the sliced axes x
 * n_wavelengths) doubles) and returns the statuses of ctd_brdf_eval for bad
 * arguments or tables, or CTD_E_NOMEM.  A plan is immutable: evaluation
 * allocates nothing and may run from any number of threads at once. */
typedef struct ctd_brdf_plan ctd_brdf_plan;
CTD_API int ctd_brdf_plan_create(ctd_brdf_plan **out, const ctd_brdf_tables *tables,
                         const ctd_material *m, size_t n_wavelengths,
                         const double *wavelengths_um, unsigned lobes);
CTD_API void ctd_brdf_plan_free(ctd_brdf_plan *plan);
/* Number of wavelengths of the plan (the length of out per point); 0 for NULL. */
CTD_API size_t ctd_brdf_plan_wavelengths(const ctd_brdf_plan *plan);
/* As ctd_brdf_eval / ctd_brdf_eval_batch with the plan's tables, material,
 * wavelengths and lobes. */
CTD_API int ctd_brdf_plan_eval(const ctd_brdf_plan *plan, const double wi[3], const double wo[3],
                       double *out, unsigned *clamped);
CTD_API int ctd_brdf_plan_eval_batch(const ctd_brdf_plan *plan, size_t n, const double *wi,
                             const double *wo, double *out, unsigned *clamped);

/* Or'ed into ctd_brdf_plan_create's lobes: also make the sampling tables
 * (ctd_brdf_plan_sample, _pdf, _albedo below). */
#define CTD_PLAN_SAMPLING 0x100u
/* Or'ed into ctd_brdf_plan_create's lobes: also make the tables that speed
 * up ctd_brdf_plan_eval_lanes for lanes with their own beta and p (conv,
 * lobe) or their own wavelengths or b (renorm) that keep the plan's c: conv,
 * renorm and the lobe table summed over their c stencil at the plan's c,
 * for every node of their other axes (0.9 MB, 1.5 MB and 21.5 MB of doubles
 * for the default tables; creation takes about 12 times the instructions of
 * a plan without them, about 1 to 5 ms, and with the lobe table about 50
 * times, about 11 ms, docs/performance.md and docs/lobe.md: asked for, so
 * that plans for one material do not pay it).  Values are unchanged to
 * rounding.  Not made under CTD_FALLBACK_DIRECT (the lanes then take the
 * typed lookups). */
#define CTD_PLAN_LANES 0x200u

/* Importance sampling, its density and the directional albedo of a plan
 * (src/runtime/sample.c, docs/sampling.md).  They need the plan's sampling
 * tables (the albedo of each lobe over cos theta_i, the inverse CDFs of the
 * EPD's slope law), which ctd_brdf_plan_create makes when CTD_PLAN_SAMPLING
 * is or'ed into its lobes (2210 single-lobe evaluations and two 97-node
 * inverse CDFs: about 9 times a plan without them, 0.7 to 1.2 ms,
 * docs/sampling.md; plans made for evaluation alone do not pay it; with
 * direct evaluators instead of tables each of those evaluations is a direct
 * one, about a minute in all).  On a plan
 * without them these functions return CTD_E_INVAL.  Like evaluation they
 * allocate nothing and may run from any number of threads at once.
 * Directions are as for ctd_brdf_plan_eval (local frame, normal +z,
 * normalised here).
 *
 * ctd_brdf_plan_sample draws wo given wi and three uniform numbers u in
 * [0, 1): one lobe of the plan, chosen with probabilities that follow the
 * lobes' albedos at cos theta_i (each at least 1.9%), then a
 * direction from that lobe's own shape (specular: the EPD's visible normals
 * through an exact mixture of Gamma laws of the slope; diffraction: its
 * fitted power law in the frequency plane; diffuse: cosine).  It returns
 * wo (unit), *pdf, the density of wo in solid angle (1/sr) of the whole
 * mixture, weight[n_wavelengths] = rho(wi, wo) cos theta_o / pdf, and
 * *lobe (may be NULL), the CTD_LOBE_* bit drawn.  A draw that leaves the
 * upper hemisphere (a facet reflecting wi below the horizon) gives CTD_OK
 * with wo, *pdf and weight all 0: the proposal's mass below the horizon, a
 * path ends there.
 * ctd_brdf_plan_pdf gives the same density for any pair (0 exactly where
 * sample never goes; > 0 wherever rho > 0).
 * ctd_brdf_plan_albedo gives out[n_wavelengths], the directional albedo
 * (integral of rho cos theta_o over the hemisphere) of the plan's lobes
 * among `lobes`, from the plan's tables: within 4e-3 absolute of a
 * brute-force quadrature over the sweep of tests/test_sample.c (largest
 * difference seen 3.3e-3, at 89 degrees).
 * Statuses: CTD_E_INVAL (outputs zeroed) for a NULL pointer, a NaN,
 * infinite or zero direction, u outside [0, 1), lobes outside
 * CTD_LOBE_ALL or cos_theta_i outside [-1, 1]; CTD_E_DOMAIN (outputs zeroed)
 * for a direction at or below the horizon (cos_theta_i <= 0), where the
 * density and the albedo are 0; else the status of ctd_brdf_plan_eval. */
CTD_API int ctd_brdf_plan_sample(const ctd_brdf_plan *plan, const double wi[3],
                                 const double u[3], double wo[3], double *pdf,
                                 double *weight, unsigned *lobe);
CTD_API int ctd_brdf_plan_pdf(const ctd_brdf_plan *plan, const double wi[3],
                              const double wo[3], double *pdf);
CTD_API int ctd_brdf_plan_albedo(const ctd_brdf_plan *plan, double cos_theta_i,
                                 unsigned lobes, double *out);
/* Batch forms: wi, u, wo are n x 3, pdf and cos_theta_i n, weight and out
 * n x n_wavelengths, lobe (may be NULL) n.  Every point is done; the call
 * returns the first failing status. */
CTD_API int ctd_brdf_plan_sample_batch(const ctd_brdf_plan *plan, size_t n, const double *wi,
                                       const double *u, double *wo, double *pdf,
                                       double *weight, unsigned *lobe);
CTD_API int ctd_brdf_plan_pdf_batch(const ctd_brdf_plan *plan, size_t n, const double *wi,
                                    const double *wo, double *pdf);
CTD_API int ctd_brdf_plan_albedo_batch(const ctd_brdf_plan *plan, size_t n,
                                       const double *cos_theta_i, unsigned lobes, double *out);

/* Per-lane inputs of a wavefront: n lanes, each with its own directions,
 * material and (optionally) wavelengths, for ctd_brdf_plan_eval_lanes.  The
 * plan gives the tables, the lobes, the number of wavelengths nw and the
 * defaults: every pointer left NULL means "the plan's value for every lane".
 * Arrays are read at element i * stride for lane i (stride 0 means 1, or nw
 * for wavelength).  Set size = sizeof(ctd_brdf_lanes) after zeroing the
 * struct, so that fields added later default to NULL / 0.  The same struct
 * is meant for per-lane sampling and pdf. */
typedef struct ctd_brdf_lanes {
    size_t size;            /* sizeof(ctd_brdf_lanes)                          */
    size_t n;               /* lanes                                            */
    /* Directions (local frame, normal +z; normalised here) as separate
     * component arrays x, y, z, all of element type dtype. */
    int dtype;              /* CTD_F32 or CTD_F64                               */
    const void *wi[3], *wo[3];
    size_t dir_stride;
    /* Materials: lane i uses materials[material[i]] (an index >= n_materials
     * is a bad material), or materials[i] when material is NULL (then
     * n_materials >= n), or the plan's material when materials is NULL.
     * Spectral arrays of a material hold nw values. */
    const ctd_material *materials;
    size_t n_materials;
    const uint32_t *material;
    /* Per-lane parameters that textures vary; a non-NULL array overrides the
     * field of the lane's material (and its spectral array, for eta, k,
     * albedo: one value for all wavelengths). */
    const double *beta, *p, *sigma_s, *b, *c, *eta, *k, *albedo;
    size_t param_stride;
    /* Wavelengths in um: nw per lane, lane i's at wavelength[i * wl_stride
     * + j]; NULL: the plan's. */
    const double *wavelength;
    size_t wl_stride;
} ctd_brdf_lanes;

/* Per-lane status of ctd_brdf_plan_eval_lanes besides CTD_OK and the
 * statuses of a failed lookup: */
#define CTD_LANE_BAD_DIRECTION CTD_E_INVAL  /* NaN, infinite or zero direction */
#define CTD_LANE_BAD_MATERIAL  CTD_E_DOMAIN /* a parameter outside its domain
                                               (ctd_material_problem's), a bad
                                               material index or wavelength */
/* Bit of clamped: a direction at or below the horizon (out 0, status OK). */
#define CTD_BRDF_HORIZON 8u

/* Evaluates every lane: out is n x nw (row i for lane i), status (may be
 * NULL) and clamped (may be NULL) n entries each.  A lane whose direction or
 * material is bad gets zeros and its status; the other lanes are evaluated
 * as ctd_brdf_eval would evaluate them with the lane's material and
 * wavelengths (the same values to rounding).  Returns CTD_OK when every lane
 * has status CTD_OK, else the status of the first lane that failed; CTD_E_INVAL
 * (nothing evaluated, outputs zeroed when not NULL) for a NULL plan, lanes
 * or out, a wrong size or dtype, or a NULL direction component.  Cost: a
 * table whose fixed coordinates the lane keeps (g1: p; renorm: b/lambda_j,
 * c; conv: p, beta, c) is read from the plan's slices; g1 and conv at other
 * coordinates along the same slice axes, renorm at other b/lambda or c
 * through its typed lookup; on a plan made with CTD_PLAN_LANES, conv at a
 * lane's own p and beta and renorm at its own b/lambda are read from the
 * tables summed over c when the lane keeps the plan's c (per lane, with
 * the default tables and 3 wavelengths: textured beta, p, sigma_s, albedo
 * 4.2 times the instructions of ctd_brdf_plan_eval instead of 10.6, 3.1
 * instead of 10.6 with the lobe table; per-lane wavelengths 2.8 instead of
 * 3.7; docs/performance.md);
 * consecutive lanes with the same material and wavelengths share their
 * set-up.  Allocates nothing, takes no locks, formats nothing; thread safe
 * on the same plan. */
CTD_API int ctd_brdf_plan_eval_lanes(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes,
                                     double *out, int *status, unsigned *clamped);

/* Per-lane evaluation with the density, and per-lane sampling, on a plan
 * with sampling tables (CTD_PLAN_SAMPLING), for a renderer's wavefront:
 * every lane its own directions, material fields and wavelengths as for
 * ctd_brdf_plan_eval_lanes, and active (may be NULL: every lane) one byte
 * per lane, 0 for a lane to skip: its outputs (status included) are left as
 * they are, so that calls with disjoint active masks (one plan each) fill
 * one set of arrays, and it costs nothing (active lanes are gathered in
 * blocks).
 *
 * The proposal is the plan's: sample draws as ctd_brdf_plan_sample draws
 * for the plan's material, and pdf is that draw's density
 * (ctd_brdf_plan_pdf), whatever the lane's material; the weight is the
 * lane's own rho (its material and wavelengths) cos theta_o / pdf.  So
 * sample and pdf agree for any lanes and the estimate is unbiased, and the
 * closer the plan's material is to the lanes', the lower its variance (a
 * renderer with textured materials groups lanes by a nearby material and
 * calls once per group with active marking the group).  The plan must have
 * every lobe the lanes have (sigma_s > 0 for a diffraction lobe, an albedo
 * > 0 for a diffuse base): the proposal has no component for a lobe its
 * plan lacks.
 *
 * ctd_brdf_plan_eval_pdf_lanes: out (n x nw) as ctd_brdf_plan_eval_lanes
 * (rho, not times cos theta_o), pdf (may be NULL: none computed) n entries,
 * 0 where rho's status is not CTD_OK or a direction is at or below the
 * horizon; status (may be NULL) n entries as ctd_brdf_plan_eval_lanes.
 * ctd_brdf_plan_sample_lanes: u[3] the components of each lane's three
 * uniform numbers in [0, 1) and wo[3] the components of the drawn unit
 * direction, both of the lanes' dtype and read or written at i *
 * dir_stride (lanes->wo is not read; weight and pdf are those of the drawn
 * direction before its rounding to float32); pdf n, weight n x nw (may be
 * NULL: no rho at the drawn direction, for a renderer that evaluates it
 * itself, as a textured material's on another plan; lanes of the plan's
 * material then skip that evaluation, and their status is that of their wi
 * and u), lobe (may be NULL) n, status (may be NULL) n.  A lane whose wi is at or below the
 * horizon, or whose draw leaves the hemisphere, gets zeros and CTD_OK; a
 * NaN, infinite or zero wi or a u outside [0, 1) gets zeros and
 * CTD_LANE_BAD_DIRECTION; a bad material zeros and CTD_LANE_BAD_MATERIAL.
 * Both return CTD_OK when every lane has status CTD_OK, else the first
 * failing lane's status; CTD_E_INVAL (nothing done, outputs zeroed when not
 * NULL) for a NULL plan, lanes or required output, a plan without sampling
 * tables or of more than 64 wavelengths, a wrong size or dtype, or a NULL
 * direction component.  They allocate nothing and are thread safe on the
 * same plan; their values equal ctd_brdf_plan_eval_lanes' and
 * ctd_brdf_plan_pdf's (sample: ctd_brdf_plan_sample's for the plan's
 * material) at the same float64 directions. */
CTD_API int ctd_brdf_plan_eval_pdf_lanes(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes,
                                         const unsigned char *active, double *out, double *pdf,
                                         int *status);
CTD_API int ctd_brdf_plan_sample_lanes(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes,
                                       const unsigned char *active, const void *const u[3],
                                       void *const wo[3], double *pdf, double *weight,
                                       unsigned *lobe, int *status);

/* Unpolarised Fresnel reflectance at cos_theta in [0, 1] for the complex
 * index eta + i k (k = 0: dielectric, with total internal reflection when
 * eta < 1).  Exact; out in [0, 1]. */
CTD_API int ctd_fresnel(double cos_theta, double eta, double k, double *out);
/* END BRDF */

/* ------------------------------------------------------------------ */
/* Generation (experimental)                                           */
/* ------------------------------------------------------------------ */

/* The generation API may still change between minor versions; it is
 * declared only when CTD_EXPERIMENTAL is defined before this header is
 * included (as zstd fences ZSTD_STATIC_LINKING_ONLY).  The stable part
 * above is what an engine needs: files, tables, lookups and the BRDF. */
#if defined(CTD_EXPERIMENTAL)

/* Override of one axis of a preset.  Fields left at their "unset" values
 * (NaN for lo/hi, 0 for n, -1 for warp) keep the preset's choice. */
typedef struct ctd_axis_override {
    const char *name;
    double lo, hi;
    size_t n;
    int warp;
    double warp_a;
    int interp;           /* 0 = preset, 1 = linear, 3 = cubic           */
} ctd_axis_override;

typedef void (*ctd_progress_fn)(void *user, const char *stage, double fraction);

typedef struct ctd_gen_opts {
    size_t size;              /* sizeof(ctd_gen_opts)                       */
    const char *range;        /* "hp17", "default" (NULL) or "compact"      */
    const char *method;       /* table-specific; NULL = the table's default */
    int dtype;                /* CTD_F32 or CTD_F64; 0 = CTD_F64            */
    int threads;              /* 0 = the CPUs this process may use          */
    double tol;               /* target max abs interpolation error; 0 = preset */
    size_t n_overrides;
    const ctd_axis_override *overrides;
    const char *command;      /* recorded verbatim in metadata "command"    */
    ctd_progress_fn progress; /* may be NULL; called from the calling thread */
    void *progress_user;
    /* Stride of the overrides array in bytes, so that ctd_axis_override can
     * grow: 0 means the layout above (sizeof(ctd_axis_override) of 0.1). */
    size_t override_size;
    /* Optional output (NULL: none): on failure, detail_size bytes receive
     * one sentence naming the argument, axis or field that was wrong and
     * why ("override 'b': lo = -1 is outside the axis's domain"). */
    char *detail;
    size_t detail_size;
    /* CTD_GEN_PLAN or 0. */
    unsigned flags;
    /* Points of the error certificate (metadata error.points): 0 = the
     * table's preset, else 16 to 1000000.  conv's and lobe's certificates
     * use exactly this many random points; g1's, renorm's and conv's hp17
     * measurement at most this many (every cell's centre when the table has
     * fewer cells).  Fewer points generate faster and measure the recorded
     * error more coarsely; for g1 and renorm the measured error also decides
     * whether a target refines the grid. */
    size_t cert_points;
} ctd_gen_opts;

/* ctd_gen_opts.flags: plan only.  The table gets the axes, nodes, channels
 * and provenance metadata that a generation with the same options would
 * start from, zero values, and the metadata key "plan"; no
 * value is computed, no error measured (no error.* keys) and no tolerance
 * refined, so it costs milliseconds where a generation may take minutes.
 * Its shape and byte size are those of the generated table unless a
 * tolerance (tol, or the preset's error.target) refines the counts.  For
 * sizing only: it is not a table to look up or write. */
#define CTD_GEN_PLAN 1u

/* Initialises opts to the defaults (size set, everything else unset). */
CTD_API void ctd_gen_opts_init(ctd_gen_opts *opts);

/* Generates table "g1", "renorm", "conv" or "lobe".  The result records in its
 * metadata the method, quadrature settings, tolerance and the measured
 * maximum interpolation error.  Bytes do not depend on opts->threads.
 * Every override must name an axis of the table, once (else
 * CTD_E_NOTFOUND, CTD_E_INVAL).  The error to meet (metadata error.target)
 * is tol, or without tol the preset's target (preset.target) unless
 * overrides set counts, warps or interpolation; a miss refines the counts,
 * and a target that cannot be met gives CTD_E_NOCONV or CTD_E_LIMIT. */
CTD_API int ctd_generate(const char *id, const ctd_gen_opts *opts, ctd_table **out);

/* The tables ctd_generate makes, NULL-terminated: "g1", "renorm", "conv",
 * "lobe". */
CTD_API const char *const *ctd_gen_tables(void);
/* The axis names that overrides of table id may use (those of every range:
 * conv's hp17 range has beta_rel where the others have beta), or its
 * generator methods with the default first; NULL-terminated, static.  NULL
 * for an id that ctd_generate does not know. */
CTD_API const char *const *ctd_gen_axes(const char *id);
CTD_API const char *const *ctd_gen_methods(const char *id);

#endif /* CTD_EXPERIMENTAL */

#ifdef __cplusplus
}
#endif
#endif /* CTD_H */
