/* SPDX-License-Identifier: MIT */
#include "fw_args.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

int fw_usage_error(const char *fmt, const char *arg)
{
    (void)fprintf(stderr, "tvid-fw: error: ");
    (void)fprintf(stderr, fmt, arg);
    (void)fprintf(stderr, "\nTry 'tvid-fw --help'.\n");
    return 2;
}

int fw_parse_u32(const char *s, unsigned long max, uint32_t *out)
{
    char *end = NULL;
    errno = 0;
    const unsigned long v = strtoul(s, &end, 0);
    if ((errno != 0) || (end == s) || (*end != '\0') || (v > max) || (s[0] == '-'))
    {
        return -1;
    }
    *out = (uint32_t)v;
    return 0;
}

int fw_parse_real(const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    const double v = strtod(s, &end);
    if ((errno != 0) || (end == s) || (*end != '\0') || !isfinite(v))
    {
        return -1;
    }
    *out = v;
    return 0;
}

int fw_seconds_to_samples(double seconds, double t_s, uint32_t *out)
{
    const double n = rint(seconds / t_s);
    if (!(n >= 0.0) || (n > 4294967295.0))
    {
        return -1;
    }
    *out = (uint32_t)n;
    return 0;
}
