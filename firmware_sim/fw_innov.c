/* SPDX-License-Identifier: MIT */
#include "fw_innov.h"

#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "fw_args.h"

const char fw_innov_usage_text[] =
    "innovation detector (libtvid tvid_innov.h; default off; durations in seconds):\n"
    "  --innov-dir A1,A2,B0,B1  a direction of theta (a1 a2 b0 b1) to test along,\n"
    "                        finite, not 0; repeatable up to TVID_INNOV_DIRS_MAX (4);\n"
    "                        switches the detector on (every other --innov-* needs it)\n"
    "  --innov-threshold X   on the statistic T, in units of its own sd (6)\n"
    "  --innov-dwell S       T above the threshold this long confirms (0.5)\n"
    "  --innov-bin S         estimating time between reference snapshots (1.0)\n"
    "  --innov-delay-bins N  snapshots between the reference and the test, 1..32 (6)\n"
    "  --innov-ref-warm S    reference estimating time before the first snapshot (15)\n"
    "  --innov-v-warm S      scored time before the scale counts (15)\n"
    "  --innov-lambda-s X    score window, 0 < X < 1 (0.99)\n"
    "  --innov-lambda-v X    scale memory, 0 < X < 1 (0.9998)\n"
    "  --innov-detect-from S nothing raised before [s] (0)\n"
    "  --innov-ref-lambda X  the reference RLS's forgetting factor (0.9995)\n"
    "  --innov-ref-nk N      its input delay (--nk's)\n"
    "  --innov-ref-start S   its estimation start [s] (--t-start's)\n"
    "                        (its input limit is --input-limit's; the defaults in\n"
    "                        seconds are at --t-s 0.01: libtvid's are sample counts)\n"
    "  --retrieve-every N    retrieve Ke .. omega_nm on every N-th estimating sample\n"
    "                        only, held between (default 1; N > 1 needs --det none\n"
    "                        and no --sigma); the verdict frame's Retrieved says which\n";

/* How an option's number is read and checked. */
typedef enum
{
    NUM_UNIT_OPEN,  /* 0 < x < 1: a forgetting factor */
    NUM_POSITIVE,   /* x > 0, finite */
    NUM_SECONDS,    /* x >= 0 seconds, converted with the sample time when applied */
    NUM_SECONDS_POS /* as NUM_SECONDS, and at least one sample */
} num_kind_t;

typedef struct
{
    int opt;
    const char *name;
    num_kind_t kind;
    const char *need; /* for the message */
} num_opt_t;

static const num_opt_t num_opts[] = {
    {FW_OPT_INNOV_THRESHOLD, "--innov-threshold", NUM_POSITIVE, "a number > 0"},
    {FW_OPT_INNOV_DWELL, "--innov-dwell", NUM_SECONDS_POS, "seconds, at least one sample"},
    {FW_OPT_INNOV_BIN, "--innov-bin", NUM_SECONDS_POS, "seconds, at least one sample"},
    {FW_OPT_INNOV_REF_WARM, "--innov-ref-warm", NUM_SECONDS, "seconds >= 0"},
    {FW_OPT_INNOV_V_WARM, "--innov-v-warm", NUM_SECONDS_POS, "seconds, at least one sample"},
    {FW_OPT_INNOV_LAMBDA_S, "--innov-lambda-s", NUM_UNIT_OPEN, "0 < X < 1"},
    {FW_OPT_INNOV_LAMBDA_V, "--innov-lambda-v", NUM_UNIT_OPEN, "0 < X < 1"},
    {FW_OPT_INNOV_DETECT_FROM, "--innov-detect-from", NUM_SECONDS, "seconds >= 0"},
    {FW_OPT_INNOV_REF_LAMBDA, "--innov-ref-lambda", NUM_UNIT_OPEN, "0 < X < 1"},
    {FW_OPT_INNOV_REF_START, "--innov-ref-start", NUM_SECONDS, "seconds >= 0"}};
#define NUM_OPTS_N ((sizeof num_opts) / (sizeof num_opts[0]))

static uint32_t slot(int opt)
{
    return (uint32_t)(opt - (int)FW_OPT_INNOV_DIR);
}

/* The option's name by slot, for messages (the order of fw_innov_opt_t). */
static const char *const opt_names[FW_INNOV_N_OPTS] = {
    "--innov-dir",     "--innov-threshold",  "--innov-dwell",      "--innov-bin",    "--innov-delay-bins",
    "--innov-ref-warm", "--innov-v-warm",     "--innov-lambda-s",   "--innov-lambda-v", "--innov-detect-from",
    "--innov-ref-lambda", "--innov-ref-nk",  "--innov-ref-start",  "--retrieve-every"};

void fw_innov_init(fw_innov_t *o)
{
    (void)memset(o, 0, sizeof *o);
}

bool fw_innov_is_option(int opt)
{
    return (opt >= (int)FW_OPT_INNOV_DIR) && (opt < (int)FW_OPT_INNOV_END);
}

/* A,B,C,D: four finite numbers, not all zero (tvid_innov_config_check's rule). */
static int parse_dir(const char *s, double d[TVID_RLS_NPARAM])
{
    char buf[256];
    uint32_t n = 0U;
    bool nonzero = false;
    char *save = NULL;
    if (strlen(s) >= sizeof buf)
    {
        return -1;
    }
    (void)strcpy(buf, s);
    for (char *tok = strtok_r(buf, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save))
    {
        if ((n >= TVID_RLS_NPARAM) || (fw_parse_real(tok, &d[n]) != 0))
        {
            return -1;
        }
        nonzero = nonzero || (d[n] > 0.0) || (d[n] < 0.0);
        n++;
    }
    return ((n == TVID_RLS_NPARAM) && nonzero) ? 0 : -1;
}

static int take_number(fw_innov_t *o, const num_opt_t *no, const char *arg)
{
    double v = 0.0;
    bool ok = fw_parse_real(arg, &v) == 0;
    switch (no->kind)
    {
    case NUM_UNIT_OPEN:
        ok = ok && (v > 0.0) && (v < 1.0);
        break;
    case NUM_POSITIVE:
        ok = ok && (v > 0.0);
        break;
    case NUM_SECONDS:
    case NUM_SECONDS_POS:
    default:
        ok = ok && (v >= 0.0) && (v <= 1e7); /* at most 116 days: whole samples fit 32 bits */
        break;
    }
    if (!ok)
    {
        char msg[128];
        (void)snprintf(msg, sizeof msg, "%s: need %s, got '%%s'", no->name, no->need);
        return fw_usage_error(msg, arg);
    }
    o->value[slot(no->opt)] = v;
    return 0;
}

int fw_innov_option(fw_innov_t *o, int opt, const char *arg)
{
    uint32_t u = 0U;
    int rc = 0;
    if (opt == (int)FW_OPT_INNOV_DIR)
    {
        if (o->n_dirs >= TVID_INNOV_DIRS_MAX)
        {
            return fw_usage_error("--innov-dir: at most TVID_INNOV_DIRS_MAX directions, at '%s'", arg);
        }
        if (parse_dir(arg, o->dir[o->n_dirs]) != 0)
        {
            return fw_usage_error("--innov-dir: need four numbers A1,A2,B0,B1, finite and not all 0, got '%s'", arg);
        }
        o->n_dirs++;
    }
    else if ((opt == (int)FW_OPT_INNOV_DELAY_BINS) || (opt == (int)FW_OPT_INNOV_REF_NK) ||
             (opt == (int)FW_OPT_RETRIEVE_EVERY))
    {
        const unsigned long max = (opt == (int)FW_OPT_INNOV_DELAY_BINS) ? (unsigned long)TVID_INNOV_DELAY_MAX
                                  : (opt == (int)FW_OPT_INNOV_REF_NK)   ? (unsigned long)TVID_NK_MAX
                                                                        : 0xFFFFFFFFUL;
        if ((fw_parse_u32(arg, max, &u) != 0) || (u == 0U))
        {
            char msg[96];
            (void)snprintf(msg, sizeof msg, "%s: need a whole number 1..%lu, got '%%s'", opt_names[slot(opt)], max);
            return fw_usage_error(msg, arg);
        }
        o->value[slot(opt)] = (double)u;
    }
    else
    {
        size_t i = 0U;
        while ((i < NUM_OPTS_N) && (num_opts[i].opt != opt))
        {
            i++;
        }
        if (i == NUM_OPTS_N)
        {
            return fw_usage_error("%s", "internal: unknown innovation option");
        }
        rc = take_number(o, &num_opts[i], arg);
    }
    if (rc == 0)
    {
        o->given[slot(opt)] = true;
        if ((opt != (int)FW_OPT_INNOV_DIR) && (opt != (int)FW_OPT_RETRIEVE_EVERY) && (o->first_other == NULL))
        {
            o->first_other = opt_names[slot(opt)];
        }
    }
    return rc;
}

static bool has(const fw_innov_t *o, int opt)
{
    return o->given[slot(opt)];
}

/* A duration option into *dst in samples (untouched when not given); @return 0 or 2. */
static int samples_of(const fw_innov_t *o, int opt, double t_s, uint32_t *dst)
{
    int rc = 0;
    if (has(o, opt))
    {
        uint32_t n = 0U;
        const bool need_one = (opt == (int)FW_OPT_INNOV_DWELL) || (opt == (int)FW_OPT_INNOV_BIN) ||
                              (opt == (int)FW_OPT_INNOV_V_WARM);
        if ((fw_seconds_to_samples(o->value[slot(opt)], t_s, &n) != 0) || (need_one && (n == 0U)))
        {
            rc = fw_usage_error("%s: the duration rounds to no sample (or too many) at this --t-s",
                                opt_names[slot(opt)]);
        }
        else
        {
            *dst = n;
        }
    }
    return rc;
}

static void real_of(const fw_innov_t *o, int opt, tvid_real_t *dst)
{
    if (has(o, opt))
    {
        *dst = (tvid_real_t)o->value[slot(opt)];
    }
}

static void count_of(const fw_innov_t *o, int opt, uint32_t *dst)
{
    if (has(o, opt))
    {
        *dst = (uint32_t)o->value[slot(opt)];
    }
}

/* The detector's settings into c (defaults already in it); the reference follows the estimator. */
static int apply_detector(const fw_innov_t *o, const tvid_pipeline_config_t *p, tvid_innov_config_t *c)
{
    const double t_s = (double)p->t_s;
    int rc = 0;
    c->n_dirs = o->n_dirs;
    for (uint32_t j = 0U; j < o->n_dirs; j++)
    {
        for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
        {
            c->dir[j][i] = (tvid_real_t)o->dir[j][i];
        }
    }
    c->ref.nk = p->rls.nk;
    c->ref.start_sample = p->rls.start_sample;
    c->ref.input_limit = p->rls.input_limit;
    real_of(o, FW_OPT_INNOV_THRESHOLD, &c->threshold);
    real_of(o, FW_OPT_INNOV_LAMBDA_S, &c->lambda_s);
    real_of(o, FW_OPT_INNOV_LAMBDA_V, &c->lambda_v);
    real_of(o, FW_OPT_INNOV_REF_LAMBDA, &c->ref.lambda);
    count_of(o, FW_OPT_INNOV_DELAY_BINS, &c->delay_bins);
    count_of(o, FW_OPT_INNOV_REF_NK, &c->ref.nk);
    static const int durations[6] = {FW_OPT_INNOV_DWELL,    FW_OPT_INNOV_BIN,         FW_OPT_INNOV_REF_WARM,
                                     FW_OPT_INNOV_V_WARM,   FW_OPT_INNOV_DETECT_FROM, FW_OPT_INNOV_REF_START};
    uint32_t *const dst[6] = {&c->dwell, &c->bin_len, &c->ref_warm, &c->v_warm, &c->detect_start,
                              &c->ref.start_sample};
    for (uint32_t i = 0U; (i < 6U) && (rc == 0); i++)
    {
        rc = samples_of(o, durations[i], t_s, dst[i]);
    }
    if ((rc == 0) && (tvid_innov_config_check(c) != TVID_OK))
    {
        rc = fw_usage_error("%s", "--innov-*: libtvid refuses the innovation detector (tvid_innov_config_check: "
                                  "the reference's lambda, nk, start and limits as --lambda's, --nk's; see --help)");
    }
    return rc;
}

int fw_innov_apply(const fw_innov_t *o, tvid_pipeline_config_t *p)
{
    int rc = 0;
    if ((o->n_dirs == 0U) && (o->first_other != NULL))
    {
        rc = fw_usage_error("%s needs the innovation detector: give its directions with --innov-dir", o->first_other);
    }
    else if ((o->n_dirs > 0U) && (TVID_WITH_INNOV == 0))
    {
        rc = fw_usage_error("%s", "--innov-dir: this libtvid is built without the innovation detector (TVID_INNOV=OFF)");
    }
    else if (o->n_dirs > 0U)
    {
        p->innov_enabled = true;
        rc = apply_detector(o, p, &p->innov);
    }
    else
    {
        /* the detector stays off */
    }
    if ((rc == 0) && has(o, FW_OPT_RETRIEVE_EVERY))
    {
        p->retrieve_every = (uint32_t)o->value[slot(FW_OPT_RETRIEVE_EVERY)];
        if ((p->retrieve_every > 1U) && ((p->n_detectors > 0U) || p->sigma.enabled))
        {
            rc = fw_usage_error("--retrieve-every: %s", "more than 1 needs an empty parameter bank (--det none) and "
                                "the uncertainty off (no --sigma, no gate): the detectors and the sd need every "
                                "retrieval");
        }
    }
    return rc;
}
