/*
 * brdf_plan.c - the CTD BRDF from C, as a renderer uses it: load the table
 * file once, make one plan per material (its constants and table slices),
 * then evaluate it per direction pair from any number of threads.
 *
 *   make build/examples/brdf_plan && build/examples/brdf_plan [tables/ctd-default.ctd]
 *
 * `make test` builds and runs it.  Prints rho(wi, wo) in 1/sr at three
 * wavelengths for a nickel-like material, and exits non-zero on any error.
 */
#include <ctd.h>

#include <math.h>
#include <stdio.h>

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "tables/ctd-default.ctd";
    const double wl[3] = {0.645, 0.526, 0.444};      /* um: R, G, B */
    const double eta[3] = {1.98, 1.76, 1.66}, k[3] = {3.74, 3.29, 2.87};
    double wi[3] = {sin(0.5), 0.0, cos(0.5)};         /* towards the light */
    double wo[3] = {-sin(0.6), 0.0, cos(0.6)};        /* towards the viewer */
    double rho[3];
    unsigned clamped;
    ctd_brdf_plan *plan = NULL;
    ctd_brdf_tables tabs = {0};
    ctd_material m = {0};
    const char *why;
    int rc;

    ctd_file *f = ctd_file_new();
    if (f == NULL || ctd_file_read(f, path) != CTD_OK) {
        fprintf(stderr, "brdf_plan: %s: %s\n", path, f ? ctd_file_detail(f) : "out of memory");
        ctd_file_free(f);
        return 1;
    }
    tabs.size = sizeof tabs;
    tabs.g1 = ctd_file_get(f, "g1");
    tabs.renorm = ctd_file_get(f, "renorm");
    tabs.conv = ctd_file_get(f, "conv");
    tabs.lobe = ctd_file_get(f, "lobe"); /* the tabulated lobe; NULL: conv's fitted form */

    m.size = sizeof m;
    m.beta = 0.15;                  /* EPD roughness and shape */
    m.p = 1.5;
    m.sigma_s = 0.03;               /* small scale: rms height, correlation length (um) */
    m.b = 1.5;
    m.c = 2.5;
    m.eta_wl = eta;                 /* complex index per wavelength */
    m.k_wl = k;
    if ((why = ctd_material_problem(&m, 3)) != NULL) {
        fprintf(stderr, "brdf_plan: material: %s\n", why);
        ctd_file_free(f);
        return 1;
    }

    rc = ctd_brdf_plan_create(&plan, &tabs, &m, 3, wl, CTD_LOBE_ALL);
    if (rc == CTD_OK)
        rc = ctd_brdf_plan_eval(plan, wi, wo, rho, &clamped); /* thread safe */
    if (rc != CTD_OK) {
        fprintf(stderr, "brdf_plan: %s\n", ctd_strerror(rc));
        ctd_brdf_plan_free(plan);
        ctd_file_free(f);
        return 1;
    }
    printf("rho = %.6g %.6g %.6g 1/sr (clamped bits %u)\n", rho[0], rho[1], rho[2], clamped);

    ctd_brdf_plan_free(plan);       /* the plan refers to the tables: free it first */
    ctd_file_free(f);
    return 0;
}
