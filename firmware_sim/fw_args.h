/* SPDX-License-Identifier: MIT */
/**
 * @file fw_args.h
 * @brief tvid-fw's option parsers, shared by main.c and fw_innov.c: strict numbers (the whole
 * argument, in range, finite), seconds to samples as tvid.Config does, and the usage error.
 */
#ifndef TVID_FW_ARGS_H
#define TVID_FW_ARGS_H

#include <stdint.h>

/** Print "tvid-fw: error: <fmt with arg>" and the --help hint on stderr; @return 2, the usage
 * error's exit status. */
int fw_usage_error(const char *fmt, const char *arg);

/** A whole unsigned number 0..max (decimal, 0x hex or 0 octal, no sign) into *out.
 * @return 0, or -1 (then *out is untouched). */
int fw_parse_u32(const char *s, unsigned long max, uint32_t *out);

/** A whole finite number into *out. @return 0, or -1 (*out untouched). */
int fw_parse_real(const char *s, double *out);

/** Seconds -> samples as tvid.Config.samples(): round half to even (Python's round) of
 * seconds / t_s, which must land in 0..2^32-1. @return 0, or -1 (*out untouched). */
int fw_seconds_to_samples(double seconds, double t_s, uint32_t *out);

#endif /* TVID_FW_ARGS_H */
