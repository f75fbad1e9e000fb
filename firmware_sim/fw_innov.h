/* SPDX-License-Identifier: MIT */
/**
 * @file fw_innov.h
 * @brief tvid-fw's options for the innovation detector (libtvid tvid_innov.h) and the sparse
 * retrieval (tvid_pipeline.h, retrieve_every): parsed one by one as getopt_long() returns
 * them, applied once every other option is known (the sample time, the estimator's nk, start
 * and input limit are their defaults and conversions).
 *
 * --innov-dir A1,A2,B0,B1 (repeatable, up to TVID_INNOV_DIRS_MAX) switches the detector on;
 * each other --innov-* option needs one. Durations are given in seconds and rounded to samples
 * as tvid.Config does (so tvid.Innovation's sample counts pass through exactly as N * T). A
 * value out of range is a usage error naming the option; what libtvid still refuses
 * (tvid_innov_config_check(), tvid_pipeline_init()) is one too.
 */
#ifndef TVID_FW_INNOV_H
#define TVID_FW_INNOV_H

#include <stdbool.h>
#include <stdint.h>

#include "tvid/tvid_pipeline.h"

/** getopt_long() values of the options (beyond main.c's). */
typedef enum
{
    FW_OPT_INNOV_DIR = 512,
    FW_OPT_INNOV_THRESHOLD,
    FW_OPT_INNOV_DWELL,
    FW_OPT_INNOV_BIN,
    FW_OPT_INNOV_DELAY_BINS,
    FW_OPT_INNOV_REF_WARM,
    FW_OPT_INNOV_V_WARM,
    FW_OPT_INNOV_LAMBDA_S,
    FW_OPT_INNOV_LAMBDA_V,
    FW_OPT_INNOV_DETECT_FROM,
    FW_OPT_INNOV_REF_LAMBDA,
    FW_OPT_INNOV_REF_NK,
    FW_OPT_INNOV_REF_START,
    FW_OPT_RETRIEVE_EVERY,
    FW_OPT_INNOV_END
} fw_innov_opt_t;

/** The entries of getopt_long()'s option table for these options. */
#define FW_INNOV_LONG_OPTIONS                                                                      \
    {"innov-dir", required_argument, NULL, FW_OPT_INNOV_DIR},                                      \
        {"innov-threshold", required_argument, NULL, FW_OPT_INNOV_THRESHOLD},                      \
        {"innov-dwell", required_argument, NULL, FW_OPT_INNOV_DWELL},                              \
        {"innov-bin", required_argument, NULL, FW_OPT_INNOV_BIN},                                  \
        {"innov-delay-bins", required_argument, NULL, FW_OPT_INNOV_DELAY_BINS},                    \
        {"innov-ref-warm", required_argument, NULL, FW_OPT_INNOV_REF_WARM},                        \
        {"innov-v-warm", required_argument, NULL, FW_OPT_INNOV_V_WARM},                            \
        {"innov-lambda-s", required_argument, NULL, FW_OPT_INNOV_LAMBDA_S},                        \
        {"innov-lambda-v", required_argument, NULL, FW_OPT_INNOV_LAMBDA_V},                        \
        {"innov-detect-from", required_argument, NULL, FW_OPT_INNOV_DETECT_FROM},                  \
        {"innov-ref-lambda", required_argument, NULL, FW_OPT_INNOV_REF_LAMBDA},                    \
        {"innov-ref-nk", required_argument, NULL, FW_OPT_INNOV_REF_NK},                            \
        {"innov-ref-start", required_argument, NULL, FW_OPT_INNOV_REF_START},                      \
    {                                                                                              \
        "retrieve-every", required_argument, NULL, FW_OPT_RETRIEVE_EVERY                           \
    }

#define FW_INNOV_N_OPTS ((uint32_t)(FW_OPT_INNOV_END - FW_OPT_INNOV_DIR))

/** What the options said; fw_innov_init() gives "nothing said". */
typedef struct
{
    uint32_t n_dirs;
    double dir[TVID_INNOV_DIRS_MAX][TVID_RLS_NPARAM];
    bool given[FW_INNOV_N_OPTS];   /**< by option, FW_OPT_INNOV_DIR first */
    double value[FW_INNOV_N_OPTS]; /**< its number (seconds for durations) */
    const char *first_other;       /**< the first --innov-* option other than --innov-dir given */
} fw_innov_t;

/** The options' part of tvid-fw --help. */
extern const char fw_innov_usage_text[];

void fw_innov_init(fw_innov_t *o);

/** true when @p opt is one of these options. */
bool fw_innov_is_option(int opt);

/** Take option @p opt with argument @p arg. @return 0, or 2 after printing the usage error. */
int fw_innov_option(fw_innov_t *o, int opt, const char *arg);

/** Write what the options said into @p p, whose t_s, rls and bank are final: the detector on
 * with its settings (its reference's nk and start default to the estimator's, its input limit
 * is the estimator's: tvid.Config does the same), retrieve_every. @return 0, or 2 after
 * printing the usage error. */
int fw_innov_apply(const fw_innov_t *o, tvid_pipeline_config_t *p);

#endif /* TVID_FW_INNOV_H */
