/*
 * fastmath.h - exp, log, x^y and 1 - e^-x for the BRDF evaluation path
 * (src/runtime/brdf.c), as static inline functions in portable C99.
 *
 * Why: glibc's exp and log are accurate and, on x86-64, dispatched to
 * FMA versions, but each is an out-of-line call after which every live
 * floating-point register must be reloaded.  Inline kernels are not faster
 * in isolation here (SSE2 only, no FMA at -O2: about 7-9 ns per call in a
 * throughput loop, like glibc's), but inside the plan path some of them
 * pay: brdf.c uses ctd__fomexp for 1 - A_spec and for decoding LOG1M
 * tables (glibc's expm1 costs twice its exp), ctd__flog for the conv
 * slice's axis warp and ctd__fexp for the conv lobe's power; the other
 * exp/log calls stayed with libm where the inline ones measured slower
 * (bench/bench_brdf; the budget is in src/runtime/brdf.c).
 *
 * Accuracy (tests/test_fastmath.c checks each against libm's extended
 * precision expl, logl, powl, expm1l over random arguments spread over the
 * whole domain, and at the special values; measured worst cases 0.51, 0.70,
 * 1.3 (1 + |y ln x|) and 1.35 ulp over its samples; denser sampling of
 * ctd__fomexp near ln 2 finds larger errors, under the 2 ulp the test
 * asserts):
 *  - ctd__fexp(x):  e^x = 2^(k/128) e^r, k = round(128 x / ln 2),
 *    r = x - k ln2/128 in [-ln2/256, ln2/256] (ln2/128 split in a 35-bit
 *    head, so that k ln2_hi/128 is exact, and a tail); e^r - 1 by its
 *    degree-5 Taylor polynomial (remainder below 6e-19 of e^x);
 *    2^(k/128) = 2^floor(k/128) (exponent bits) times a table value 2^(j/128)
 *    held as a double plus its rounding error.  Within about 0.6 ulp.
 *    |x| >= 708 (results that overflow, underflow or are subnormal),
 *    infinities and NaN go to libm's exp.
 *  - ctd__flog(x):  x = 2^k z, z in [0.6875, 1.375), split by the top seven
 *    bits of the mantissa into 128 intervals of centre c (c = 1 on the two
 *    next to 1); z - c is exact (Sterbenz), r = (z - c)/c is (z - c) times
 *    the table's 1/c (relative error 2^-52 in r, so below 2^-60 in ln z),
 *    |r| <= 1/128, ln(1 + r) = r + r^2 q(r) with q of degree 5 fitted to
 *    absolute error 2e-16; ln x = k ln 2 + ln c + ln(1 + r), summed with the
 *    rounding errors of the two large additions carried.  Within about
 *    0.6 ulp, no division.  Zero, negative, subnormal, infinite and NaN
 *    arguments go to libm's log.
 *  - ctd__fpow(x, y) = ctd__fexp(y ctd__flog(x)) for x > 0: relative error
 *    about (1 + |y ln x|) ulp, like e^(y ln x) with libm (pow itself is
 *    within 1 ulp).
 *  - ctd__fomexp(x) = 1 - e^-x for x >= 0: x P(x) = x + x (x P1(x)), P a
 *    degree-10 polynomial fitted to (1 - e^-x)/x on [0, ln 2] (relative
 *    error 3e-17: the accuracy of expm1 for small x), and 1 - ctd__fexp(-x)
 *    above ln 2 where the subtraction is exact (Sterbenz); within 2 ulp.
 *    From 38 on, e^-x < 2^-54 and the correctly rounded value is 1, which
 *    is returned: no path calls libm.
 *  - ctd__fexp_core and ctd__flog_core: the kernels alone, for callers that
 *    guarantee |x| < 708, resp. a positive normal finite x; an inlined
 *    kernel with no libm call on any path lets the compiler keep the
 *    caller's values in registers (every SSE register is caller-saved).
 * Coefficients were fitted here (weighted least squares on Chebyshev
 * nodes in 50-digit arithmetic, mpmath) and the tables computed with
 * mpmath, not taken from any library.
 */
#ifndef CTD_FASTMATH_H
#define CTD_FASTMATH_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

static inline uint64_t ctd__fm_bits(double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static inline double ctd__fm_double(uint64_t u)
{
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
}

#define CTD__FM_LN2_HI 0x1.62e42fefa3800p-1   /* 42 bits: k ln2_hi exact for |k| < 2^11 */
#define CTD__FM_LN2_LO 0x1.ef35793c76730p-45  /* ln 2 - ln2_hi                          */
#define CTD__FM_LN2N_HI 0x1.62e42fef80000p-8  /* ln2/128, 35 bits: k ln2n_hi exact      */
#define CTD__FM_LN2N_LO 0x1.1cf79abc9e3b4p-43 /* ln2/128 - ln2n_hi                      */
#define CTD__FM_N_LN2 0x1.71547652b82fep+7    /* 128 / ln 2                             */
#define CTD__FM_SHIFT 0x1.8p52                /* x + SHIFT - SHIFT rounds to an integer */

/* 2^(j/128) = hi + lo, j = 0..127 (hi the nearest double, lo the rest) */
static const double ctd__fm_exp2t[2 * 128] = {
    0x1.0000000000000p+0, 0x0.0p+0,
    0x1.0163da9fb3335p+0, 0x1.b61299ab8cdb7p-54,
    0x1.02c9a3e778061p+0, -0x1.19083535b085dp-56,
    0x1.04315e86e7f85p+0, -0x1.0a31c1977c96ep-54,
    0x1.059b0d3158574p+0, 0x1.d73e2a475b465p-55,
    0x1.0706b29ddf6dep+0, -0x1.c91dfe2b13c27p-55,
    0x1.0874518759bc8p+0, 0x1.186be4bb284ffp-57,
    0x1.09e3ecac6f383p+0, 0x1.1487818316136p-54,
    0x1.0b5586cf9890fp+0, 0x1.8a62e4adc610bp-54,
    0x1.0cc922b7247f7p+0, 0x1.01edc16e24f71p-54,
    0x1.0e3ec32d3d1a2p+0, 0x1.03a1727c57b53p-59,
    0x1.0fb66affed31bp+0, -0x1.b9bedc44ebd7bp-57,
    0x1.11301d0125b51p+0, -0x1.6c51039449b3ap-54,
    0x1.12abdc06c31ccp+0, -0x1.1b514b36ca5c7p-58,
    0x1.1429aaea92de0p+0, -0x1.32fbf9af1369ep-54,
    0x1.15a98c8a58e51p+0, 0x1.2406ab9eeab0ap-55,
    0x1.172b83c7d517bp+0, -0x1.19041b9d78a76p-55,
    0x1.18af9388c8deap+0, -0x1.11023d1970f6cp-54,
    0x1.1a35beb6fcb75p+0, 0x1.e5b4c7b4968e4p-55,
    0x1.1bbe084045cd4p+0, -0x1.95386352ef607p-54,
    0x1.1d4873168b9aap+0, 0x1.e016e00a2643cp-54,
    0x1.1ed5022fcd91dp+0, -0x1.1df98027bb78cp-54,
    0x1.2063b88628cd6p+0, 0x1.dc775814a8495p-55,
    0x1.21f49917ddc96p+0, 0x1.2a97e9494a5eep-55,
    0x1.2387a6e756238p+0, 0x1.9b07eb6c70573p-54,
    0x1.251ce4fb2a63fp+0, 0x1.ac155bef4f4a4p-55,
    0x1.26b4565e27cddp+0, 0x1.2bd339940e9d9p-55,
    0x1.284dfe1f56381p+0, -0x1.a4c3a8c3f0d7ep-54,
    0x1.29e9df51fdee1p+0, 0x1.612e8afad1255p-55,
    0x1.2b87fd0dad990p+0, -0x1.10adcd6381aa4p-59,
    0x1.2d285a6e4030bp+0, 0x1.0024754db41d5p-54,
    0x1.2ecafa93e2f56p+0, 0x1.1ca0f45d52383p-56,
    0x1.306fe0a31b715p+0, 0x1.6f46ad23182e4p-55,
    0x1.32170fc4cd831p+0, 0x1.a9ce78e18047cp-55,
    0x1.33c08b26416ffp+0, 0x1.32721843659a6p-54,
    0x1.356c55f929ff1p+0, -0x1.b5cee5c4e4628p-55,
    0x1.371a7373aa9cbp+0, -0x1.63aeabf42eae2p-54,
    0x1.38cae6d05d866p+0, -0x1.e958d3c9904bdp-54,
    0x1.3a7db34e59ff7p+0, -0x1.5e436d661f5e3p-56,
    0x1.3c32dc313a8e5p+0, -0x1.efff8375d29c3p-54,
    0x1.3dea64c123422p+0, 0x1.ada0911f09ebcp-55,
    0x1.3fa4504ac801cp+0, -0x1.7d023f956f9f3p-54,
    0x1.4160a21f72e2ap+0, -0x1.ef3691c309278p-58,
    0x1.431f5d950a897p+0, -0x1.1c7dde35f7999p-55,
    0x1.44e086061892dp+0, 0x1.89b7a04ef80d0p-59,
    0x1.46a41ed1d0057p+0, 0x1.c944bd1648a76p-54,
    0x1.486a2b5c13cd0p+0, 0x1.3c1a3b69062f0p-56,
    0x1.4a32af0d7d3dep+0, 0x1.9cb62f3d1be56p-54,
    0x1.4bfdad5362a27p+0, 0x1.d4397afec42e2p-56,
    0x1.4dcb299fddd0dp+0, 0x1.8ecdbbc6a7833p-54,
    0x1.4f9b2769d2ca7p+0, -0x1.4b309d25957e3p-54,
    0x1.516daa2cf6642p+0, -0x1.f768569bd93efp-55,
    0x1.5342b569d4f82p+0, -0x1.07abe1db13cadp-55,
    0x1.551a4ca5d920fp+0, -0x1.d689cefede59bp-55,
    0x1.56f4736b527dap+0, 0x1.9bb2c011d93adp-54,
    0x1.58d12d497c7fdp+0, 0x1.295e15b9a1de8p-55,
    0x1.5ab07dd485429p+0, 0x1.6324c054647adp-54,
    0x1.5c9268a5946b7p+0, 0x1.c4b1b816986a2p-60,
    0x1.5e76f15ad2148p+0, 0x1.ba6f93080e65ep-54,
    0x1.605e1b976dc09p+0, -0x1.3e2429b56de47p-54,
    0x1.6247eb03a5585p+0, -0x1.383c17e40b497p-54,
    0x1.6434634ccc320p+0, -0x1.c483c759d8933p-55,
    0x1.6623882552225p+0, -0x1.bb60987591c34p-54,
    0x1.68155d44ca973p+0, 0x1.038ae44f73e65p-57,
    0x1.6a09e667f3bcdp+0, -0x1.bdd3413b26456p-54,
    0x1.6c012750bdabfp+0, -0x1.2895667ff0b0dp-56,
    0x1.6dfb23c651a2fp+0, -0x1.bbe3a683c88abp-57,
    0x1.6ff7df9519484p+0, -0x1.83c0f25860ef6p-55,
    0x1.71f75e8ec5f74p+0, -0x1.16e4786887a99p-55,
    0x1.73f9a48a58174p+0, -0x1.0a8d96c65d53cp-54,
    0x1.75feb564267c9p+0, -0x1.0245957316dd3p-54,
    0x1.780694fde5d3fp+0, 0x1.866b80a02162dp-54,
    0x1.7a11473eb0187p+0, -0x1.41577ee04992fp-55,
    0x1.7c1ed0130c132p+0, 0x1.f124cd1164dd6p-54,
    0x1.7e2f336cf4e62p+0, 0x1.05d02ba15797ep-56,
    0x1.80427543e1a12p+0, -0x1.27c86626d972bp-54,
    0x1.82589994cce13p+0, -0x1.d4c1dd41532d8p-54,
    0x1.8471a4623c7adp+0, -0x1.8d684a341cdfbp-55,
    0x1.868d99b4492edp+0, -0x1.fc6f89bd4f6bap-54,
    0x1.88ac7d98a6699p+0, 0x1.994c2f37cb53ap-54,
    0x1.8ace5422aa0dbp+0, 0x1.6e9f156864b27p-54,
    0x1.8cf3216b5448cp+0, -0x1.0d55e32e9e3aap-56,
    0x1.8f1ae99157736p+0, 0x1.5cc13a2e3976cp-55,
    0x1.9145b0b91ffc6p+0, -0x1.dd6792e582524p-54,
    0x1.93737b0cdc5e5p+0, -0x1.75fc781b57ebcp-57,
    0x1.95a44cbc8520fp+0, -0x1.64b7c96a5f039p-56,
    0x1.97d829fde4e50p+0, -0x1.d185b7c1b85d1p-54,
    0x1.9a0f170ca07bap+0, -0x1.173bd91cee632p-54,
    0x1.9c49182a3f090p+0, 0x1.c7c46b071f2bep-56,
    0x1.9e86319e32323p+0, 0x1.824ca78e64c6ep-56,
    0x1.a0c667b5de565p+0, -0x1.359495d1cd533p-54,
    0x1.a309bec4a2d33p+0, 0x1.6305c7ddc36abp-54,
    0x1.a5503b23e255dp+0, -0x1.d2f6edb8d41e1p-54,
    0x1.a799e1330b358p+0, 0x1.bcb7ecac563c7p-54,
    0x1.a9e6b5579fdbfp+0, 0x1.0fac90ef7fd31p-54,
    0x1.ac36bbfd3f37ap+0, -0x1.f9234cae76cd0p-55,
    0x1.ae89f995ad3adp+0, 0x1.7a1cd345dcc81p-54,
    0x1.b0e07298db666p+0, -0x1.bdef54c80e425p-54,
    0x1.b33a2b84f15fbp+0, -0x1.2805e3084d708p-57,
    0x1.b59728de5593ap+0, -0x1.c71dfbbba6de3p-54,
    0x1.b7f76f2fb5e47p+0, -0x1.5584f7e54ac3bp-56,
    0x1.ba5b030a1064ap+0, -0x1.efcd30e54292ep-54,
    0x1.bcc1e904bc1d2p+0, 0x1.23dd07a2d9e84p-55,
    0x1.bf2c25bd71e09p+0, -0x1.efdca3f6b9c73p-54,
    0x1.c199bdd85529cp+0, 0x1.11065895048ddp-55,
    0x1.c40ab5fffd07ap+0, 0x1.b4537e083c60ap-54,
    0x1.c67f12e57d14bp+0, 0x1.2884dff483cadp-54,
    0x1.c8f6d9406e7b5p+0, 0x1.1acbc48805c44p-56,
    0x1.cb720dcef9069p+0, 0x1.503cbd1e949dbp-56,
    0x1.cdf0b555dc3fap+0, -0x1.dd83b53829d72p-55,
    0x1.d072d4a07897cp+0, -0x1.cbc3743797a9cp-54,
    0x1.d2f87080d89f2p+0, -0x1.d487b719d8578p-54,
    0x1.d5818dcfba487p+0, 0x1.2ed02d75b3707p-55,
    0x1.d80e316c98398p+0, -0x1.11ec18beddfe8p-54,
    0x1.da9e603db3285p+0, 0x1.c2300696db532p-54,
    0x1.dd321f301b460p+0, 0x1.2da5778f018c3p-54,
    0x1.dfc97337b9b5fp+0, -0x1.1a5cd4f184b5cp-54,
    0x1.e264614f5a129p+0, -0x1.7b627817a1496p-54,
    0x1.e502ee78b3ff6p+0, 0x1.39e8980a9cc8fp-55,
    0x1.e7a51fbc74c83p+0, 0x1.2d522ca0c8de2p-54,
    0x1.ea4afa2a490dap+0, -0x1.e9c23179c2893p-54,
    0x1.ecf482d8e67f1p+0, -0x1.c93f3b411ad8cp-54,
    0x1.efa1bee615a27p+0, 0x1.dc7f486a4b6b0p-54,
    0x1.f252b376bba97p+0, 0x1.3a1a5bf0d8e43p-54,
    0x1.f50765b6e4540p+0, 0x1.9d3e12dd8a18bp-54,
    0x1.f7bfdad9cbe14p+0, -0x1.dbb12d006350ap-54,
    0x1.fa7c1819e90d8p+0, 0x1.74853f3a5931ep-55,
    0x1.fd3c22b8f71f1p+0, 0x1.2eb74966579e7p-57,
};
/* interval i of z: centre c (z - c exact), 1/c, ln c = hi + lo; c = 1 on the two
 * intervals next to 1, so that r = z - 1 is exact there */
static const double ctd__fm_logt[4 * 128] = {
    0x1.6100000000000p-1, 0x1.734f0c541fe8dp+0, -0x1.7cc7f7db46a0ep-2, 0x1.8438023cdc3d3p-56,
    0x1.6300000000000p-1, 0x1.713786d9c7c09p+0, -0x1.76feecb947175p-2, 0x1.118d9eb4ea362p-56,
    0x1.6500000000000p-1, 0x1.6f26016f26017p+0, -0x1.713e33a46a17cp-2, 0x1.9367a05ae38d3p-56,
    0x1.6700000000000p-1, 0x1.6d1a62681c861p+0, -0x1.6b85b4cffa3fdp-2, 0x1.8af2c8dafcb08p-57,
    0x1.6900000000000p-1, 0x1.6b1490aa31a3dp+0, -0x1.65d558d4ce00bp-2, 0x1.7605a4748480ap-56,
    0x1.6b00000000000p-1, 0x1.691473a88d0c0p+0, -0x1.602d08af091ecp-2, 0x1.6e8920c09b73fp-58,
    0x1.6d00000000000p-1, 0x1.6719f3601671ap+0, -0x1.5a8cadbbedfa1p-2, 0x1.e6c2bdfb3e037p-58,
    0x1.6f00000000000p-1, 0x1.6524f853b4aa3p+0, -0x1.54f431b7be1a9p-2, 0x1.aacfdbbdab914p-56,
    0x1.7100000000000p-1, 0x1.63356b88ac0dep+0, -0x1.4f637ebba9810p-2, 0x1.58cb3124b9245p-56,
    0x1.7300000000000p-1, 0x1.614b36831ae94p+0, -0x1.49da7f3bcc41fp-2, 0x1.9964a168ccacap-57,
    0x1.7500000000000p-1, 0x1.5f66434292dfcp+0, -0x1.44591e0539f49p-2, 0x1.2b125247b0fa5p-56,
    0x1.7700000000000p-1, 0x1.5d867c3ece2a5p+0, -0x1.3edf463c1683ep-2, -0x1.83d680d3c1084p-56,
    0x1.7900000000000p-1, 0x1.5babcc647fa91p+0, -0x1.396ce359bbf54p-2, 0x1.ce2b31b31e8b0p-58,
    0x1.7b00000000000p-1, 0x1.59d61f123ccaap+0, -0x1.3401e12aecba1p-2, 0x1.cd55b8a4746c0p-58,
    0x1.7d00000000000p-1, 0x1.5805601580560p+0, -0x1.2e9e2bce12286p-2, -0x1.8251a3b83d97ap-62,
    0x1.7f00000000000p-1, 0x1.56397ba7c52e2p+0, -0x1.2941afb186b7cp-2, 0x1.856e61c515740p-57,
    0x1.8100000000000p-1, 0x1.54725e6bb82fep+0, -0x1.23ec5991eba49p-2, -0x1.bb75d1addf870p-60,
    0x1.8300000000000p-1, 0x1.52aff56a8054bp+0, -0x1.1e9e1678899f4p-2, -0x1.512c3749a1e4ep-56,
    0x1.8500000000000p-1, 0x1.50f22e111c4c5p+0, -0x1.1956d3b9bc2fap-2, -0x1.7b9d68d50a15dp-56,
    0x1.8700000000000p-1, 0x1.4f38f62dd4c9bp+0, -0x1.14167ef367783p-2, -0x1.e0936abd4fa6ep-62,
    0x1.8900000000000p-1, 0x1.4d843bedc2c4cp+0, -0x1.0edd060b78081p-2, 0x1.92b49ef282b09p-57,
    0x1.8b00000000000p-1, 0x1.4bd3edda68fe1p+0, -0x1.09aa572e6c6d4p-2, -0x1.43c2e68684d53p-57,
    0x1.8d00000000000p-1, 0x1.4a27fad76014ap+0, -0x1.047e60cde83b8p-2, 0x1.0779634061cbcp-56,
    0x1.8f00000000000p-1, 0x1.4880522014880p+0, -0x1.feb2233ea07cdp-3, -0x1.8de00938b4c40p-61,
    0x1.9100000000000p-1, 0x1.46dce34596066p+0, -0x1.f474b134df229p-3, 0x1.27c77ded76aadp-58,
    0x1.9300000000000p-1, 0x1.453d9e2c776cap+0, -0x1.ea4449f04aaf5p-3, 0x1.d33919ab94074p-57,
    0x1.9500000000000p-1, 0x1.43a2730abee4dp+0, -0x1.e020cc6235ab5p-3, -0x1.fea48dd7b81d1p-58,
    0x1.9700000000000p-1, 0x1.420b5265e5951p+0, -0x1.d60a17f903515p-3, 0x1.c0df841a71b7ap-57,
    0x1.9900000000000p-1, 0x1.40782d10e6566p+0, -0x1.cc000c9db3c52p-3, -0x1.53d154280394fp-57,
    0x1.9b00000000000p-1, 0x1.3ee8f42a5af07p+0, -0x1.c2028ab17f9b4p-3, -0x1.f11aa3853a5f1p-57,
    0x1.9d00000000000p-1, 0x1.3d5d991aa75c6p+0, -0x1.b811730b823d2p-3, -0x1.a0ee735d9f0ecp-60,
    0x1.9f00000000000p-1, 0x1.3bd60d9232955p+0, -0x1.ae2ca6f672bd4p-3, -0x1.ab5ca9eaa088ap-57,
    0x1.a100000000000p-1, 0x1.3a524387ac822p+0, -0x1.a454082e6ab05p-3, -0x1.df207dc5c34c6p-58,
    0x1.a300000000000p-1, 0x1.38d22d366088ep+0, -0x1.9a8778debaa38p-3, -0x1.f47dfd871f87fp-57,
    0x1.a500000000000p-1, 0x1.3755bd1c945eep+0, -0x1.90c6db9fcbcd9p-3, -0x1.054473941ad99p-57,
    0x1.a700000000000p-1, 0x1.35dce5f9f2af8p+0, -0x1.871213750e994p-3, -0x1.d685f35eea2a0p-57,
    0x1.a900000000000p-1, 0x1.34679ace01346p+0, -0x1.7d6903caf5ad0p-3, 0x1.ac5f0c075b847p-59,
    0x1.ab00000000000p-1, 0x1.32f5ced6a1dfap+0, -0x1.73cb9074fd14dp-3, 0x1.521a000b4cf01p-57,
    0x1.ad00000000000p-1, 0x1.3187758e9ebb6p+0, -0x1.6a399dabbd383p-3, -0x1.96332bd4b341fp-57,
    0x1.af00000000000p-1, 0x1.301c82ac40260p+0, -0x1.60b3100b09476p-3, 0x1.5b2623e05016bp-58,
    0x1.b100000000000p-1, 0x1.2eb4ea1fed14bp+0, -0x1.5737cc9018cddp-3, -0x1.4f4d710fec38ep-57,
    0x1.b300000000000p-1, 0x1.2d50a012d50a0p+0, -0x1.4dc7b897bc1c8p-3, 0x1.927d47803c5f4p-57,
    0x1.b500000000000p-1, 0x1.2bef98e5a3711p+0, -0x1.4462b9dc9b3dcp-3, 0x1.629c46c186385p-58,
    0x1.b700000000000p-1, 0x1.2a91c92f3c105p+0, -0x1.3b08b6757f2a9p-3, -0x1.70d6cdf05266cp-60,
    0x1.b900000000000p-1, 0x1.293725bb804a5p+0, -0x1.31b994d3a4f85p-3, 0x1.c4716bdfc0cc9p-58,
    0x1.bb00000000000p-1, 0x1.27dfa38a1ce4dp+0, -0x1.28753bc11aba5p-3, 0x1.6394d9fa33311p-57,
    0x1.bd00000000000p-1, 0x1.268b37cd60127p+0, -0x1.1f3b925f25d41p-3, -0x1.62c9ef939ac5dp-59,
    0x1.bf00000000000p-1, 0x1.2539d7e9177b2p+0, -0x1.160c8024b27b1p-3, 0x1.2d56ff61c2bfbp-57,
    0x1.c100000000000p-1, 0x1.23eb79717605bp+0, -0x1.0ce7ecdccc28dp-3, 0x1.692a0055dc959p-57,
    0x1.c300000000000p-1, 0x1.22a0122a0122ap+0, -0x1.03cdc0a51ec0dp-3, -0x1.39e2d3f8b7d10p-57,
    0x1.c500000000000p-1, 0x1.21579804855e6p+0, -0x1.f57bc7d9005dbp-4, 0x1.9361574fb24e2p-58,
    0x1.c700000000000p-1, 0x1.2012012012012p+0, -0x1.e3707ee30487bp-4, -0x1.09ccecd579d99p-58,
    0x1.c900000000000p-1, 0x1.1ecf43c7fb84cp+0, -0x1.d179788219364p-4, -0x1.9daf7df76ad2ap-59,
    0x1.cb00000000000p-1, 0x1.1d8f5672e4abdp+0, -0x1.bf968769fca11p-4, 0x1.cdc9f6f5f38c7p-59,
    0x1.cd00000000000p-1, 0x1.1c522fc1ce059p+0, -0x1.adc77ee5aea8cp-4, -0x1.37d8f39bee659p-58,
    0x1.cf00000000000p-1, 0x1.1b17c67f2bae3p+0, -0x1.9c0c32d4d2548p-4, -0x1.fb0be3ccc1532p-59,
    0x1.d100000000000p-1, 0x1.19e0119e0119ep+0, -0x1.8a6477a91dc29p-4, 0x1.fa83214904842p-59,
    0x1.d300000000000p-1, 0x1.18ab083902bdbp+0, -0x1.78d02263d82d3p-4, -0x1.abca5b4fdb880p-58,
    0x1.d500000000000p-1, 0x1.1778a191bd684p+0, -0x1.674f089365a7ap-4, 0x1.9acd8b33f8fdcp-58,
    0x1.d700000000000p-1, 0x1.1648d50fc3201p+0, -0x1.55e10050e0384p-4, 0x1.45f9d61c68c1bp-58,
    0x1.d900000000000p-1, 0x1.151b9a3fdd5c9p+0, -0x1.4485e03dbdfadp-4, -0x1.1ba349aadbc6ep-58,
    0x1.db00000000000p-1, 0x1.13f0e8d344724p+0, -0x1.333d7f8183f4bp-4, -0x1.a92afc8ef70b1p-58,
    0x1.dd00000000000p-1, 0x1.12c8b89edc0acp+0, -0x1.2207b5c78549ep-4, 0x1.cc0fbce104eaap-58,
    0x1.df00000000000p-1, 0x1.11a3019a74826p+0, -0x1.10e45b3cae831p-4, 0x1.a4a128d192686p-58,
    0x1.e100000000000p-1, 0x1.107fbbe011080p+0, -0x1.ffa6911ab9301p-5, 0x1.cd9f1f95c2eedp-59,
    0x1.e300000000000p-1, 0x1.0f5edfab325a2p+0, -0x1.dda8adc67ee4ep-5, -0x1.4e6c986f44c55p-59,
    0x1.e500000000000p-1, 0x1.0e40655826011p+0, -0x1.bbcebfc68f420p-5, -0x1.e5cf3a0f56f72p-60,
    0x1.e700000000000p-1, 0x1.0d24456359e3ap+0, -0x1.9a187b573de7cp-5, 0x1.727626c86b3abp-59,
    0x1.e900000000000p-1, 0x1.0c0a7868b4171p+0, -0x1.788595a3577bap-5, -0x1.e5ef898b67923p-59,
    0x1.eb00000000000p-1, 0x1.0af2f722eecb5p+0, -0x1.5715c4c03ceefp-5, 0x1.bbf88ec501b56p-61,
    0x1.ed00000000000p-1, 0x1.09ddba6af8360p+0, -0x1.35c8bfaa1306bp-5, 0x1.50830a65543a4p-63,
    0x1.ef00000000000p-1, 0x1.08cabb37565e2p+0, -0x1.149e3e4005a8dp-5, 0x1.53482d1f9d7d7p-61,
    0x1.f100000000000p-1, 0x1.07b9f29b8eae2p+0, -0x1.e72bf2813ce51p-6, -0x1.75b44595cab18p-60,
    0x1.f300000000000p-1, 0x1.06ab59c7912fbp+0, -0x1.a55f548c5c43fp-6, -0x1.ec1a5f86d41f9p-62,
    0x1.f500000000000p-1, 0x1.059eea0727586p+0, -0x1.63d6178690bd6p-6, 0x1.8ed4d357c9c97p-64,
    0x1.f700000000000p-1, 0x1.04949cc1664c5p+0, -0x1.228fb1fea2e28p-6, 0x1.cd7b66e01c26dp-61,
    0x1.f900000000000p-1, 0x1.038c6b78247fcp+0, -0x1.c317384c75f06p-7, -0x1.806208c04c220p-61,
    0x1.fb00000000000p-1, 0x1.02864fc7729e9p+0, -0x1.41929f96832f0p-7, 0x1.c5517f64bc223p-61,
    0x1.fd00000000000p-1, 0x1.0182436517a37p+0, -0x1.8121214586b54p-8, -0x1.c14b9f9377a1dp-65,
    0x1.0000000000000p+0, 0x1.0000000000000p+0, 0x0.0p+0, 0x0.0p+0,
    0x1.0000000000000p+0, 0x1.0000000000000p+0, 0x0.0p+0, 0x0.0p+0,
    0x1.0300000000000p+0, 0x1.fa11caa01fa12p-1, 0x1.7dc475f810a77p-7, -0x1.16d7687d3df21p-62,
    0x1.0500000000000p+0, 0x1.f6310aca0dbb5p-1, 0x1.3cea44346a575p-6, -0x1.0cb5a902b3a1cp-62,
    0x1.0700000000000p+0, 0x1.f25f644230ab5p-1, 0x1.b9fc027af9198p-6, -0x1.0ae69229dc868p-64,
    0x1.0900000000000p+0, 0x1.ee9c7f8458e02p-1, 0x1.1b0d98923d980p-5, -0x1.e9ae889bac481p-60,
    0x1.0b00000000000p+0, 0x1.eae807aba01ebp-1, 0x1.58a5bafc8e4d5p-5, -0x1.ce55c2b4e2b72p-59,
    0x1.0d00000000000p+0, 0x1.e741aa59750e4p-1, 0x1.95c830ec8e3ebp-5, 0x1.f5a0e80520bf2p-59,
    0x1.0f00000000000p+0, 0x1.e3a9179dc1a73p-1, 0x1.d276b8adb0b52p-5, 0x1.1e3c53257fd47p-61,
    0x1.1100000000000p+0, 0x1.e01e01e01e01ep-1, 0x1.075983598e471p-4, 0x1.80da5333c45b8p-59,
    0x1.1300000000000p+0, 0x1.dca01dca01dcap-1, 0x1.253f62f0a1417p-4, -0x1.c125963fc4cfdp-62,
    0x1.1500000000000p+0, 0x1.d92f2231e7f8ap-1, 0x1.42edcbea646f0p-4, 0x1.ddd4f935996c9p-59,
    0x1.1700000000000p+0, 0x1.d5cac807572b2p-1, 0x1.60658a93750c4p-4, -0x1.388458ec21b6ap-58,
    0x1.1900000000000p+0, 0x1.d272ca3fc5b1ap-1, 0x1.7da766d7b12cdp-4, -0x1.eeedfcdd94131p-58,
    0x1.1b00000000000p+0, 0x1.cf26e5c44bfc6p-1, 0x1.9ab42462033adp-4, -0x1.2099e1c184e8ep-59,
    0x1.1d00000000000p+0, 0x1.cbe6d9601cbe7p-1, 0x1.b78c82bb0eda1p-4, 0x1.0878cf0327e21p-61,
    0x1.1f00000000000p+0, 0x1.c8b265afb8a42p-1, 0x1.d4313d66cb35dp-4, 0x1.790dd951d90fap-58,
    0x1.2100000000000p+0, 0x1.c5894d10d4986p-1, 0x1.f0a30c01162a6p-4, 0x1.85f325c5bbacdp-58,
    0x1.2300000000000p+0, 0x1.c26b5392ea01cp-1, 0x1.0671512ca596ep-3, 0x1.50c647eb86499p-58,
    0x1.2500000000000p+0, 0x1.bf583ee868d8bp-1, 0x1.14785846742acp-3, 0x1.a28813e3a7f07p-57,
    0x1.2700000000000p+0, 0x1.bc4fd65883e7bp-1, 0x1.2266f190a5acbp-3, 0x1.f547bf1809e88p-57,
    0x1.2900000000000p+0, 0x1.b951e2b18ff23p-1, 0x1.303d718e47fd3p-3, -0x1.6b9c7d96091fap-63,
    0x1.2b00000000000p+0, 0x1.b65e2e3beee05p-1, 0x1.3dfc2b0ecc62ap-3, -0x1.ab3a8e7d81017p-58,
    0x1.2d00000000000p+0, 0x1.b37484ad806cep-1, 0x1.4ba36f39a55e5p-3, 0x1.68981bcc36756p-57,
    0x1.2f00000000000p+0, 0x1.b094b31d922a4p-1, 0x1.59338d9982086p-3, -0x1.65d22aa8ad7cfp-58,
    0x1.3100000000000p+0, 0x1.adbe87f94905ep-1, 0x1.66acd4272ad51p-3, -0x1.0900e4e1ea8b2p-58,
    0x1.3300000000000p+0, 0x1.aaf1d2f87ebfdp-1, 0x1.740f8f54037a5p-3, -0x1.b264062a84cdbp-58,
    0x1.3500000000000p+0, 0x1.a82e65130e159p-1, 0x1.815c0a14357ebp-3, -0x1.4be48073a0564p-58,
    0x1.3700000000000p+0, 0x1.a574107688a4ap-1, 0x1.8e928de886d41p-3, -0x1.569d851a56770p-57,
    0x1.3900000000000p+0, 0x1.a2c2a87c51ca0p-1, 0x1.9bb362e7dfb83p-3, 0x1.575e31f003e0cp-57,
    0x1.3b00000000000p+0, 0x1.a01a01a01a01ap-1, 0x1.a8becfc882f19p-3, -0x1.e8c37918c39ebp-58,
    0x1.3d00000000000p+0, 0x1.9d79f176b682dp-1, 0x1.b5b519e8fb5a4p-3, 0x1.ba27fdc19e1a0p-57,
    0x1.3f00000000000p+0, 0x1.9ae24ea5510dap-1, 0x1.c2968558c18c1p-3, -0x1.73dee38a3fb6bp-57,
    0x1.4100000000000p+0, 0x1.9852f0d8ec0ffp-1, 0x1.cf6354e09c5dcp-3, 0x1.239a07d55b695p-57,
    0x1.4300000000000p+0, 0x1.95cbb0be377aep-1, 0x1.dc1bca0abec7dp-3, 0x1.834c51998b6fcp-57,
    0x1.4500000000000p+0, 0x1.934c67f9b2ce6p-1, 0x1.e8c0252aa5a60p-3, -0x1.6e03a39bfc89bp-59,
    0x1.4700000000000p+0, 0x1.90d4f120190d5p-1, 0x1.f550a564b7b37p-3, 0x1.c5f6dfd018c37p-61,
    0x1.4900000000000p+0, 0x1.8e6527af1373fp-1, 0x1.00e6c45ad501dp-2, -0x1.cb9568ff6feadp-57,
    0x1.4b00000000000p+0, 0x1.8bfce8062ff3ap-1, 0x1.071b85fcd590dp-2, 0x1.d1707f97bde80p-58,
    0x1.4d00000000000p+0, 0x1.899c0f601899cp-1, 0x1.0d46b579ab74bp-2, 0x1.03ec81c3cbd92p-57,
    0x1.4f00000000000p+0, 0x1.87427bcc092b9p-1, 0x1.136870293a8b0p-2, 0x1.7b66298edd24ap-56,
    0x1.5100000000000p+0, 0x1.84f00c2780614p-1, 0x1.1980d2dd4236fp-2, 0x1.9d3d1b0e4d147p-56,
    0x1.5300000000000p+0, 0x1.82a4a0182a4a0p-1, 0x1.1f8ff9e48a2f3p-2, -0x1.c9fdf9a0c4b07p-56,
    0x1.5500000000000p+0, 0x1.8060180601806p-1, 0x1.2596010df763ap-2, -0x1.0f76c57075e9ep-58,
    0x1.5700000000000p+0, 0x1.7e225515a4f1dp-1, 0x1.2b9303ab89d25p-2, -0x1.896b5fd852ad4p-56,
    0x1.5900000000000p+0, 0x1.7beb3922e017cp-1, 0x1.31871c9544185p-2, -0x1.51acc4c09b379p-60,
    0x1.5b00000000000p+0, 0x1.79baa6bb6398bp-1, 0x1.3772662bfd85bp-2, -0x1.b5629d8117de7p-59,
    0x1.5d00000000000p+0, 0x1.77908119ac60dp-1, 0x1.3d54fa5c1f710p-2, -0x1.e3265c6a1c98dp-56,
    0x1.5f00000000000p+0, 0x1.756cac201756dp-1, 0x1.432ef2a04e814p-2, -0x1.29931715ac903p-56,
};


/* e^x for |x| < 708 (the caller guarantees it), within about 0.6 ulp:
 * ctd__fexp without the test and without a call to libm, so that the
 * code around an inlined use keeps its values in registers. */
static inline double ctd__fexp_core(double x)
{
    double kd, r, r2, p, hi, lo, sc;
    uint64_t ki;
    unsigned j;
    kd = x * CTD__FM_N_LN2 + CTD__FM_SHIFT;
    ki = ctd__fm_bits(kd); /* low bits: k in two's complement */
    kd -= CTD__FM_SHIFT;
    r = (x - kd * CTD__FM_LN2N_HI) - kd * CTD__FM_LN2N_LO;
    r2 = r * r;
    /* e^r - 1 */
    p = r + r2 * ((0.5 + r * (1.0 / 6.0)) + r2 * (1.0 / 24.0 + r * (1.0 / 120.0)));
    j = (unsigned)(ki & 127u);
    hi = ctd__fm_exp2t[2 * j];
    lo = ctd__fm_exp2t[2 * j + 1];
    /* 2^floor(k/128): |x| < 708 keeps the biased exponent in [1, 2046]; the
     * constant part of ki (the shift) leaves through the top */
    sc = ctd__fm_double(((ki >> 7) + 1023u) << 52);
    return sc * (hi + (lo + hi * p));
}

/* e^x, within about 0.6 ulp; libm's exp for |x| >= 708, inf and NaN. */
static inline double ctd__fexp(double x)
{
    if (!(fabs(x) < 708.0))
        return exp(x);
    return ctd__fexp_core(x);
}

/* ln x for a positive, normal, finite x (the caller guarantees it), within
 * about 0.6 ulp: ctd__flog without the test and the call to libm. */
static inline double ctd__flog_core(double x)
{
    uint64_t ix = ctd__fm_bits(x), tmp;
    const double *t;
    double z, r, k, q, a, b, e1, hi, lo;
    int ke;
    tmp = ix - 0x3fe6000000000000u; /* z = x / 2^k in [0x1.6p-1, 0x1.6p0) */
    ke = (int)(tmp >> 52);          /* k mod 4096 */
    k = (double)(ke >= 2048 ? ke - 4096 : ke);
    z = ctd__fm_double(ix - (tmp & 0xfff0000000000000u));
    t = ctd__fm_logt + 4 * (size_t)((tmp >> 45) & 127u);
    r = (z - t[0]) * t[1];
    q = (-0x1.fffffffffffffp-2 + r * 0x1.55555555549a1p-2) +
        (r * r) * ((-0x1.000000009c2c3p-2 + r * 0x1.99999e04cf361p-3) +
                   (r * r) * (-0x1.55551936aa0ccp-3 + r * 0x1.219bb41b5249bp-3));
    /* k ln2_hi + ln c_hi + r with the rounding of both additions kept:
     * |k ln2_hi| >= ln 2 > |ln c| when k != 0, and |ln c| > |r| when c != 1 */
    a = k * CTD__FM_LN2_HI; /* exact */
    b = a + t[2];
    e1 = (a - b) + t[2];
    hi = b + r;
    lo = (b - hi) + r;
    return hi + (lo + (e1 + (k * CTD__FM_LN2_LO + t[3]) + r * r * q));
}

/* ln x, within about 0.6 ulp; libm's log for x <= 0, subnormal, inf, NaN. */
static inline double ctd__flog(double x)
{
    /* normal positive finite: biased exponent in [1, 2046], sign clear */
    if (ctd__fm_bits(x) - 0x0010000000000000u >= 0x7fe0000000000000u)
        return log(x);
    return ctd__flog_core(x);
}

/* x^y = e^(y ln x) for x > 0. */
static inline double ctd__fpow(double x, double y)
{
    return ctd__fexp(y * ctd__flog(x));
}

/* x + x (x P1(x)) = 1 - e^-x for 0 <= x <= ln 2. */
static inline double ctd__fm_omexp_poly(double x)
{
    double x2 = x * x, x4 = x2 * x2, x8 = x4 * x4, p;
    /* p = (P(x) - 1) / x = c1 + c2 x + ... + c10 x^9 */
    p = ((-0x1.fffffffffffa2p-2 + x * 0x1.5555555552bcep-3) +
         x2 * (-0x1.555555546f8b8p-5 + x * 0x1.111110e82693ep-7)) +
        x4 * ((-0x1.6c16b8e3fd2e2p-10 + x * 0x1.a018e4985c6eep-13) +
              x2 * (-0x1.a00200b1fa610p-16 + x * 0x1.708f734e4e6b3p-19)) +
        x8 * (-0x1.1c6d00332a81fp-22 + x * 0x1.39560ff07ac0dp-26);
    return x + x * (x * p); /* the exact x leads */
}

/* 1 - e^-x for x >= 0 (NaN for NaN).  Above 38, e^-x < 2^-54 and
 * 1 - e^-x rounds to 1 exactly, so no call to libm is needed anywhere. */
static inline double ctd__fomexp(double x)
{
    if (x < 0x1.62e42fefa39efp-1)
        return ctd__fm_omexp_poly(x);
    if (!(x >= 38.0))
        return 1.0 - ctd__fexp_core(-x); /* also NaN: NaN */
    return 1.0;
}

#endif
