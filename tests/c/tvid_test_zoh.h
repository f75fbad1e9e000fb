/* SPDX-License-Identifier: MIT */
/*
 * tvid_test_zoh.h - the tests' own forward zero-order hold (continuous model ->
 * discrete ARX theta), an oracle independent of the library's inverse: the
 * matrix exponential of the (balanced) companion matrix augmented with B, by a
 * Taylor series with scaling and squaring, in long double.
 */
#ifndef TVID_TEST_ZOH_H
#define TVID_TEST_ZOH_H

#include <math.h>
#include <string.h>


typedef struct
{
    double a1c, a2c, b0c, b1c;
} ct_t;

/* exp(M) of a 3x3 matrix: scale to norm <= 1/2, 30 Taylor terms, square back.
 * In long double, so that the oracle's own rounding stays well below the double
 * precision of the library under test (x86: 64-bit significand). */
typedef long double ld_t;

static inline void expm3(ld_t m[3][3], ld_t out[3][3])
{
    ld_t norm = 0.0L;
    for (int i = 0; i < 3; i++)
    {
        ld_t row = 0.0L;
        for (int j = 0; j < 3; j++)
        {
            row += fabsl(m[i][j]);
        }
        norm = (row > norm) ? row : norm;
    }
    int squarings = 0;
    ld_t scale = 1.0L;
    while ((norm * scale) > 0.5L)
    {
        scale *= 0.5L;
        squarings++;
    }
    ld_t x[3][3];
    ld_t term[3][3];
    ld_t e[3][3];
    for (int i = 0; i < 3; i++)
    {
        for (int j = 0; j < 3; j++)
        {
            x[i][j] = m[i][j] * scale;
            term[i][j] = (i == j) ? 1.0L : 0.0L;
            e[i][j] = term[i][j];
        }
    }
    for (int n = 1; n <= 30; n++)
    {
        ld_t next[3][3];
        for (int i = 0; i < 3; i++)
        {
            for (int j = 0; j < 3; j++)
            {
                ld_t acc = 0.0L;
                for (int k = 0; k < 3; k++)
                {
                    acc += term[i][k] * x[k][j];
                }
                next[i][j] = acc / (ld_t)n;
            }
        }
        for (int i = 0; i < 3; i++)
        {
            for (int j = 0; j < 3; j++)
            {
                term[i][j] = next[i][j];
                e[i][j] += next[i][j];
            }
        }
    }
    for (int s = 0; s < squarings; s++)
    {
        ld_t sq[3][3];
        for (int i = 0; i < 3; i++)
        {
            for (int j = 0; j < 3; j++)
            {
                ld_t acc = 0.0L;
                for (int k = 0; k < 3; k++)
                {
                    acc += e[i][k] * e[k][j];
                }
                sq[i][j] = acc;
            }
        }
        memcpy(e, sq, sizeof(e));
    }
    memcpy(out, e, sizeof(e));
}

/*
 * ZOH of Hc(s) = (b0c s + b1c)/(s^2 + a1c s + a2c). The state x1 is scaled by
 * w = sqrt|a2c| so that the companion matrix is balanced ([[0 w][-a2c/w -a1c]]):
 * the transfer function is invariant under the similarity, and the exponential
 * of a balanced matrix is accurate. exp([[A B][0 0]] T) = [[Phi Gamma][0 1]];
 * H(z) = C adj(zI - Phi) Gamma / det(zI - Phi). a2 = det(Phi) is taken from
 * the identity det(exp(A T)) = exp(trace(A) T), which has no cancellation for
 * stiff models; the matrix determinant is kept in *det_phi as a self-check.
 */
static inline void zoh_forward_ld(const ct_t *c, double t_s, ld_t theta[4], ld_t *det_phi)
{
    const ld_t a1c = (ld_t)c->a1c;
    const ld_t a2c = (ld_t)c->a2c;
    const ld_t t = (ld_t)t_s;
    ld_t w = sqrtl(fabsl(a2c));
    if (w < 1e-300L)
    {
        w = 1.0L;
    }
    ld_t m[3][3] = {{0.0L, w * t, 0.0L}, {(-a2c / w) * t, -a1c * t, t}, {0.0L, 0.0L, 0.0L}};
    ld_t e[3][3];
    expm3(m, e);
    const ld_t c0 = (ld_t)c->b1c / w;
    const ld_t c1 = (ld_t)c->b0c;
    const ld_t g0 = e[0][2];
    const ld_t g1 = e[1][2];
    theta[0] = -(e[0][0] + e[1][1]);
    theta[1] = expl(-a1c * t);
    *det_phi = (e[0][0] * e[1][1]) - (e[0][1] * e[1][0]);
    theta[2] = (c0 * g0) + (c1 * g1);
    const ld_t v0 = (-e[1][1] * g0) + (e[0][1] * g1);
    const ld_t v1 = (e[1][0] * g0) - (e[0][0] * g1);
    theta[3] = (c0 * v0) + (c1 * v1);
}

/* The same, rounded to double: the theta handed to the library. */
static inline void zoh_forward(const ct_t *c, double t_s, double theta[4])
{
    ld_t th[4];
    ld_t det_phi;
    zoh_forward_ld(c, t_s, th, &det_phi);
    for (int i = 0; i < 4; i++)
    {
        theta[i] = (double)th[i];
    }
}


/* The continuous model of pilot parameters Ke, Kedot, zeta_nm, omega_nm. */
static inline ct_t ct_of_pilot(double ke, double kedot, double zeta, double omega)
{
    const double a2c = omega * omega;
    ct_t c = {2.0 * zeta * omega, a2c, kedot * a2c, ke * a2c};
    return c;
}

#endif /* TVID_TEST_ZOH_H */
