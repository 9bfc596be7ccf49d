/*
 * engine.c - what a rendering engine links: libctd's runtime alone.  It
 * loads a table file, checks the library version, does one lookup in each
 * table and evaluates a BRDF plan.  It uses the stable part of ctd.h only
 * (no CTD_EXPERIMENTAL), and linked statically against libctd.a it pulls in
 * none of the generators, quadrature, zonal harmonics, threads or
 * exporters: `make test` builds it and checks its symbols
 * (tests/link/check-engine.sh), and prints its text size.
 *
 *   make build/examples/engine && build/examples/engine [tables/ctd-default.ctd]
 */
#include <ctd.h>

#include <stdio.h>

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "tables/ctd-default.ctd";
    const double wl[3] = {0.645, 0.526, 0.444}; /* um */
    const double wi[3] = {0.3, 0.1, 0.95}, wo[3] = {-0.4, 0.0, 0.92};
    double g, t, cv[3], rho[3];
    unsigned cl = 0, any = 0;
    ctd_brdf_tables tabs = {0};
    ctd_material m = {0};
    ctd_brdf_plan *plan = NULL;
    ctd_file *f;
    int rc;

    if (ctd_version_number() != CTD_VERSION_NUMBER) {
        fprintf(stderr, "engine: built with ctd %s, running with %s\n", CTD_VERSION_STRING,
                ctd_version());
        return 1;
    }
    f = ctd_file_new();
    if (f == NULL || ctd_file_read(f, path) != CTD_OK) {
        fprintf(stderr, "engine: %s: %s\n", path, f ? ctd_file_detail(f) : "out of memory");
        ctd_file_free(f);
        return 1;
    }
    tabs.size = sizeof tabs;
    tabs.g1 = ctd_file_get(f, "g1");
    tabs.renorm = ctd_file_get(f, "renorm");
    tabs.conv = ctd_file_get(f, "conv");
    tabs.lobe = ctd_file_get(f, "lobe"); /* the tabulated lobe; NULL: conv's fitted form */
    rc = ctd_g1_lookup(tabs.g1, 1.5, 0.3, &g, &cl);
    any |= cl;
    if (rc == CTD_OK)
        rc = ctd_renorm_lookup(tabs.renorm, 0.5, 3.0, 2.5, &t, &cl);
    any |= cl;
    if (rc == CTD_OK)
        rc = ctd_conv_lookup(tabs.conv, 1.5, 0.15, 2.5, 2.0, cv, &cl);
    any |= cl;

    m.size = sizeof m;
    m.beta = 0.15;
    m.p = 1.5;
    m.sigma_s = 0.03;
    m.b = 1.5;
    m.c = 2.5;
    m.eta = 1.98;
    m.k = 3.74;
    if (rc == CTD_OK)
        rc = ctd_brdf_plan_create(&plan, &tabs, &m, 3, wl, CTD_LOBE_ALL);
    if (rc == CTD_OK)
        rc = ctd_brdf_plan_eval(plan, wi, wo, rho, &cl);
    if (rc != CTD_OK) {
        fprintf(stderr, "engine: %s\n", ctd_strerror(rc));
        ctd_brdf_plan_free(plan);
        ctd_file_free(f);
        return 1;
    }
    printf("ctd %s: G1 = %.6f, T = %.6f, conv = (%.6g, %.6g), rho = %.5f %.5f %.5f 1/sr"
           " (clamped %u/%u)\n", ctd_version(), g, t, cv[0], cv[1], rho[0], rho[1], rho[2],
           any, cl);
    ctd_brdf_plan_free(plan);
    ctd_file_free(f);
    return 0;
}
