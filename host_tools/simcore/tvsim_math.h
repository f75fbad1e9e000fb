/* SPDX-License-Identifier: MIT */
/**
 * @file tvsim_math.h
 * @brief Elementary functions whose results IEEE-754 alone fixes: the same bits on every CPU.
 *
 * The simulator's results must not depend on the machine that computes them. Vectorised
 * library functions (numpy's exp/log/sin dispatched to AVX2 or AVX-512 code, libm's FMA
 * variants chosen at load time) return results that differ in the last bit between CPUs, and
 * every later sample of a closed loop inherits the difference. These functions use only
 * IEEE-754 operations with one correctly rounded result each (+ - * / sqrt, floor, fabs,
 * ldexp) in a fixed order, and this file is compiled with floating-point contraction off
 * (no fused multiply-add), so on any IEEE-754 binary64 machine they return the same bits.
 *
 * Method: Cody-Waite argument reduction (ln 2 in two parts, pi/2 in four) and Taylor
 * polynomials, evaluated by Horner's rule, on the reduced interval. They are not correctly
 * rounded; the accuracy, checked against mpmath in tests/python/test_sim_numerics.py:
 *
 * | function | domain | error |
 * |---|---|---|
 * | tvsim_exp | all x | <= 2 ulp (0 below -745.13, +inf above 709.78) |
 * | tvsim_expm1 | all x | <= 3 ulp |
 * | tvsim_log | x > 0 | <= 2 ulp (-inf at 0, NaN below) |
 * | tvsim_sin, tvsim_cos | abs(x) < TVSIM_TRIG_MAX | <= 2 ulp of the result, or 2^-60 absolute; NaN beyond |
 * | tvsim_sinh, tvsim_cosh | abs(x) <= 710 | <= 3 ulp |
 *
 * NaN in gives NaN out. None sets errno or raises floating-point exceptions on purpose.
 */
#ifndef TVSIM_MATH_H
#define TVSIM_MATH_H

#ifdef __cplusplus
extern "C" {
#endif

/** Largest |x| the trigonometric reduction keeps exact (2^26 pi/2, about 1.05e8). */
#define TVSIM_TRIG_MAX 105414357.0

double tvsim_exp(double x);
double tvsim_expm1(double x);
double tvsim_log(double x);
double tvsim_sin(double x);
double tvsim_cos(double x);
double tvsim_sinh(double x);
double tvsim_cosh(double x);

#ifdef __cplusplus
}
#endif

#endif /* TVSIM_MATH_H */
