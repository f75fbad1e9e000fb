/* SPDX-License-Identifier: MIT */
/* tvid-fw: the adaptive support computer as a Linux process. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fw_args.h"
#include "fw_innov.h"
#include "port.h"
#include "tvid/tvid_node.h"

static volatile sig_atomic_t stop_signal = 0;

static void on_signal(int sig)
{
    stop_signal = sig;
}

/* --help, up to the innovation detector's options */
static const char usage_head[] =
    "usage: tvid-fw [--bus pipe|IFNAME] [options]\n"
    "\n"
    "The libtvid adaptive support computer: receives e/u frames (protocol/tvid.dbc),\n"
    "runs the identification pipeline and sends one burst of 6 output frames\n"
    "(Ke, Kedot, zeta_nm, omega_nm, detection, health) per sample; 4 more with --sigma\n"
    "(their standard deviations, ids N+16..N+19), 2 more with --innov-dir (the\n"
    "innovation statistic N+20 and the verdict N+21), all before detection and health.\n"
    "\n"
    "bus:\n"
    "  --bus pipe            candump -L lines on stdin, outputs as candump -L lines on\n"
    "                        stdout (default; replay a log with: tvid-fw < log)\n"
    "  --bus IFNAME          SocketCAN raw socket on IFNAME (e.g. vcan0)\n"
    "protocol:\n"
    "  --id-base N           identifier base, 0..2026 (default 200: e N, u N+1, outputs\n"
    "                        N+10..N+15, sigmas N+16..N+19, innovation N+20, N+21)\n"
    "  --node-id N           our CANaerospace node-id (default 20)\n"
    "  --plant-node N        node-id e/u frames must carry (default 10)\n"
    "  --ft                  expect the forcing function (PlantFt, id N+2) too: a sample\n"
    "                        needs e, u and ft, and ft reaches the pipeline (default off:\n"
    "                        PlantFt frames are foreign traffic)\n"
    "receive policy (protocol/README.md):\n"
    "  --reorder N           reorder window in samples, 0..16 (default 0)\n"
    "  --max-hold N          lost samples bridged by hold, 0..100 (default 2)\n"
    "  --gap-timeout S       silence [s] that restarts the sequence, 0 = off (default 1.0)\n"
    "estimator (defaults: the paper's, as tvid.Config):\n"
    "  --lambda X            forgetting factor (0.99609)\n"
    "  --theta0 A1,A2,B0,B1  initial estimate (-1.85,0.85,0.08,-0.08)\n"
    "  --p0 X                initial covariance P0 = p0 I (1e4)\n"
    "  --trace-max X         windup cap on trace(P) (4 p0)\n"
    "  --nk N                input delay in samples (28)\n"
    "  --t-start S           estimation starts at [s] (3.0)\n"
    "  --t-s S               sample time [s] (0.01)\n"
    "  --input-limit X       largest accepted |e|, |u| (1e4)\n"
    "  --rls-form F          covariance update: conventional (the paper's) or ud\n"
    "                        (Bierman's, P positive definite by construction); default\n"
    "                        libtvid's for this build: ud in float, conventional in double\n"
    "  --detect-from S       detectors ignore samples before [s] (0)\n"
    "uncertainty (libtvid tvid_sigma.h; default off):\n"
    "  --sigma               publish the sd of Ke, Kedot, zeta_nm, omega_nm and flag\n"
    "                        Converging while the sd of Ke or Kedot exceeds the level\n"
    "  --sigma-level X       that level, relative to the parameter (0.2); implies --sigma\n"
    "detectors (default: Ke,MA,delta=0.06 and Kedot,MA,delta=0.02):\n"
    "  --det SPEC            add a detector; the first --det replaces the default bank.\n"
    "                        SPEC = PARAM,METHOD[,delta=X][,dT=S][,n_s=N][,centre=X]\n"
    "                               [,side=both|above|below][,h=X][,gate=X]\n"
    "                        PARAM Ke|Kedot|zeta|omega|TL; METHOD (tvid.Detector's):\n"
    "                          MA|TICA|CUSUM         absolute delta (CUSUM: and h)\n"
    "                          MA-REL|TICA-REL       band delta |c|, c the MA or centre\n"
    "                                                (TICA-REL: centre != 0)\n"
    "                          MA-SIGMA|CUSUM-SIGMA  delta (and h) in units of the\n"
    "                                                window's sd (n_s >= 2)\n"
    "                        defaults as tvid.Detector: delta 0.02, dT 3, n_s 1500,\n"
    "                        centre 0, both, h 0; gate X > 0: the detector skips\n"
    "                        estimates whose sd exceeds X times the parameter\n"
    "                        (tvid_pipeline.h det_gate); implies --sigma\n"
    "  --det none            an empty bank (parameters only, no detection)\n"
    ;

/* after fw_innov_usage_text (fw_innov.c): the rest of --help */
static const char usage_tail[] =
    "  -q, --quiet           no start-up line on stderr\n"
    "  -h, --help            this text\n"
    "\n"
    "SIGINT/SIGTERM (or the end of stdin with --bus pipe) stop it cleanly: complete\n"
    "samples still waiting in the reorder window are processed first (missing ones\n"
    "before them count as lost); the exact\n"
    "counters are printed on stderr as one line 'tvid-fw: counters key=value ...'.\n"
    "Exit status: 0 clean stop, 1 run-time error, 2 usage error.\n";

typedef struct
{
    const char *spec; /* the --det argument, for messages */
    tvid_param_t param;
    tvid_detect_config_t cfg;
    double dT;
    double gate;
} det_spec_t;

/* METHOD: tvid.Detector's method names (host_tools/tvid/lib/pipeline.py, _METHODS). */
typedef struct
{
    const char *name;
    tvid_detect_kind_t kind;
} det_method_t;

static const det_method_t det_methods[] = {
    {"MA", TVID_DETECT_MA},
    {"TICA", TVID_DETECT_TICA},
    {"CUSUM", TVID_DETECT_CUSUM},
    {"MA-REL", TVID_DETECT_MA_REL},
    {"TICA-REL", TVID_DETECT_TICA_REL},
    {"MA-SIGMA", TVID_DETECT_MA_SIGMA},
    {"CUSUM-SIGMA", TVID_DETECT_CUSUM_SIGMA}};
#define DET_METHODS_N ((sizeof det_methods) / (sizeof det_methods[0]))

typedef enum
{
    DET_OK = 0,
    DET_BAD_SPEC,  /* malformed, or a bad key or value */
    DET_BAD_PARAM, /* unknown PARAM (in bad) */
    DET_BAD_METHOD /* unknown METHOD (in bad) */
} det_parse_t;

#define DET_SPEC_MAX 256U

/* Parses SPEC into d (d->spec = spec); an unknown PARAM or METHOD is copied into bad. */
static det_parse_t parse_det(const char *spec, det_spec_t *d, char bad[DET_SPEC_MAX])
{
    char buf[DET_SPEC_MAX];
    bad[0] = '\0';
    if (strlen(spec) >= sizeof buf)
    {
        return DET_BAD_SPEC;
    }
    d->spec = spec;
    (void)strcpy(buf, spec);
    d->cfg.kind = TVID_DETECT_MA;
    d->cfg.side = TVID_SIDE_BOTH;
    d->cfg.delta = (tvid_real_t)0.02;
    d->cfg.centre = (tvid_real_t)0.0;
    d->cfg.threshold = (tvid_real_t)0.0;
    d->cfg.ma_len = 1500U;
    d->dT = 3.0;
    d->gate = 0.0;
    char *save = NULL;
    char *tok = strtok_r(buf, ",", &save);
    if (tok == NULL)
    {
        return DET_BAD_SPEC;
    }
    if (strcmp(tok, "Ke") == 0)
    {
        d->param = TVID_PARAM_KE;
    }
    else if (strcmp(tok, "Kedot") == 0)
    {
        d->param = TVID_PARAM_KEDOT;
    }
    else if ((strcmp(tok, "zeta") == 0) || (strcmp(tok, "zeta_nm") == 0))
    {
        d->param = TVID_PARAM_ZETA;
    }
    else if ((strcmp(tok, "omega") == 0) || (strcmp(tok, "omega_nm") == 0))
    {
        d->param = TVID_PARAM_OMEGA;
    }
    else if (strcmp(tok, "TL") == 0)
    {
        d->param = TVID_PARAM_TL;
    }
    else
    {
        (void)snprintf(bad, DET_SPEC_MAX, "%s", tok);
        return DET_BAD_PARAM;
    }
    tok = strtok_r(NULL, ",", &save);
    if (tok == NULL)
    {
        return DET_BAD_SPEC;
    }
    size_t m = 0U;
    while ((m < DET_METHODS_N) && (strcmp(tok, det_methods[m].name) != 0))
    {
        m++;
    }
    if (m == DET_METHODS_N)
    {
        (void)snprintf(bad, DET_SPEC_MAX, "%s", tok);
        return DET_BAD_METHOD;
    }
    d->cfg.kind = det_methods[m].kind;
    while ((tok = strtok_r(NULL, ",", &save)) != NULL)
    {
        char *eq = strchr(tok, '=');
        double v = 0.0;
        if (eq == NULL)
        {
            return DET_BAD_SPEC;
        }
        *eq = '\0';
        const char *key = tok;
        const char *val = eq + 1;
        if (strcmp(key, "side") == 0)
        {
            if (strcmp(val, "both") == 0)
            {
                d->cfg.side = TVID_SIDE_BOTH;
            }
            else if (strcmp(val, "above") == 0)
            {
                d->cfg.side = TVID_SIDE_ABOVE;
            }
            else if (strcmp(val, "below") == 0)
            {
                d->cfg.side = TVID_SIDE_BELOW;
            }
            else
            {
                return DET_BAD_SPEC;
            }
        }
        else if (strcmp(key, "n_s") == 0)
        {
            if (fw_parse_u32(val, 0xFFFFFFFFUL, &d->cfg.ma_len) != 0)
            {
                return DET_BAD_SPEC;
            }
        }
        else if (fw_parse_real(val, &v) != 0)
        {
            return DET_BAD_SPEC;
        }
        else if (strcmp(key, "delta") == 0)
        {
            d->cfg.delta = (tvid_real_t)v;
        }
        else if (strcmp(key, "dT") == 0)
        {
            d->dT = v;
        }
        else if (strcmp(key, "centre") == 0)
        {
            d->cfg.centre = (tvid_real_t)v;
        }
        else if (strcmp(key, "h") == 0)
        {
            d->cfg.threshold = (tvid_real_t)v;
        }
        else if (strcmp(key, "gate") == 0)
        {
            d->gate = v;
        }
        else
        {
            return DET_BAD_SPEC;
        }
    }
    return DET_OK;
}

/* The usage error for what parse_det() refused: an unknown PARAM or METHOD (bad) named, with
 * the names it knows, else the whole SPEC. */
static int det_parse_error(det_parse_t rc, const char *spec, const char *bad)
{
    if (rc == DET_BAD_PARAM)
    {
        return fw_usage_error("--det: unknown PARAM '%s' (Ke|Kedot|zeta|omega|TL)", bad);
    }
    if (rc != DET_BAD_METHOD)
    {
        return fw_usage_error("--det: bad SPEC '%s' (see --help)", spec);
    }
    char names[DET_SPEC_MAX] = ""; /* "MA|TICA|...": the names fill a fifth of it */
    size_t n = 0U;
    for (size_t m = 0U; m < DET_METHODS_N; m++)
    {
        const int w =
            snprintf(&names[n], (sizeof names) - n, "%s%s", (m == 0U) ? "" : "|", det_methods[m].name);
        if ((w < 0) || ((size_t)w >= ((sizeof names) - n)))
        {
            break;
        }
        n += (size_t)w;
    }
    char msg[2U * DET_SPEC_MAX];
    (void)snprintf(msg, sizeof msg, "--det: unknown METHOD '%s' (%s)", bad, names);
    return fw_usage_error("%s", msg);
}

/* Why tvid_detect_config_check (tvid_detect.h) refuses a detector. */
#if TVID_WITH_SCALE_FREE
#define DET_REFUSED_BUILD ""
#else
#define DET_REFUSED_BUILD "; this build has no scale-free methods (TVID_SCALE_FREE=OFF)"
#endif
#define DET_STR_(x) #x
#define DET_STR(x) DET_STR_(x)
#define DET_REFUSED                                                                                \
    "--det: libtvid refuses '%s' (tvid_detect_config_check: delta, h >= 0; n_s 1.."               \
    DET_STR(TVID_MA_LEN_MAX) ", >= 2 for *-SIGMA; TICA-REL needs centre != 0" DET_REFUSED_BUILD ")"

static int parse_theta0(const char *s, tvid_real_t theta0[TVID_RLS_NPARAM])
{
    char buf[256];
    double v[TVID_RLS_NPARAM];
    uint32_t n = 0U;
    char *save = NULL;
    if (strlen(s) >= sizeof buf)
    {
        return -1;
    }
    (void)strcpy(buf, s);
    for (char *tok = strtok_r(buf, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save))
    {
        if ((n >= TVID_RLS_NPARAM) || (fw_parse_real(tok, &v[n]) != 0))
        {
            return -1;
        }
        n++;
    }
    if (n != TVID_RLS_NPARAM)
    {
        return -1;
    }
    for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
    {
        theta0[i] = (tvid_real_t)v[i];
    }
    return 0;
}

/* ---- output sink: node -> port ---------------------------------------------- */

typedef struct
{
    port_t *port;
    bool gone; /* the output (stdout pipe) is closed */
} sink_t;

static void emit(void *ctx, const tvid_can_frame_t *frames, size_t n)
{
    sink_t *s = ctx;
    if (!s->gone && (s->port->send(s->port, frames, n) != 0))
    {
        s->gone = true;
    }
}

static void print_counters(const tvid_node_t *node, const port_t *port)
{
    const tvid_node_counters_t *c = tvid_node_counters(node);
    (void)fprintf(stderr,
                  "tvid-fw: counters frames=%llu foreign=%llu rejected=%llu rej_rtr=%llu "
                  "rej_length=%llu rej_data_type=%llu rej_service=%llu rej_node=%llu "
                  "rej_nonfinite=%llu duplicate=%llu late=%llu samples=%llu lost=%llu "
                  "bridged=%llu gaps=%llu resyncs=%llu input_rejected=%llu bursts=%llu "
                  "health_extra=%llu bad_lines=%llu tx_frames=%llu tx_errors=%llu\n",
                  (unsigned long long)c->frames, (unsigned long long)c->foreign,
                  (unsigned long long)c->rejected, (unsigned long long)c->rej_rtr,
                  (unsigned long long)c->rej_length, (unsigned long long)c->rej_data_type,
                  (unsigned long long)c->rej_service, (unsigned long long)c->rej_node,
                  (unsigned long long)c->rej_nonfinite, (unsigned long long)c->duplicate,
                  (unsigned long long)c->late, (unsigned long long)c->samples,
                  (unsigned long long)c->lost, (unsigned long long)c->bridged,
                  (unsigned long long)c->gaps, (unsigned long long)c->resyncs,
                  (unsigned long long)c->input_rejected, (unsigned long long)c->bursts,
                  (unsigned long long)c->health_extra, (unsigned long long)port->stats.bad_lines,
                  (unsigned long long)port->stats.tx_frames, (unsigned long long)port->stats.tx_errors);
}

enum
{
    OPT_BUS = 256,
    OPT_ID_BASE,
    OPT_NODE_ID,
    OPT_PLANT_NODE,
    OPT_REORDER,
    OPT_MAX_HOLD,
    OPT_GAP_TIMEOUT,
    OPT_LAMBDA,
    OPT_P0,
    OPT_TRACE_MAX,
    OPT_NK,
    OPT_T_START,
    OPT_T_S,
    OPT_INPUT_LIMIT,
    OPT_RLS_FORM,
    OPT_DETECT_FROM,
    OPT_DET,
    OPT_THETA0,
    OPT_FT,
    OPT_SIGMA,
    OPT_SIGMA_LEVEL
};

static tvid_node_t node; /* about 52 kB: static, not on the stack */

int main(int argc, char **argv)
{
    static const struct option opts[] = {
        {"bus", required_argument, NULL, OPT_BUS},
        {"id-base", required_argument, NULL, OPT_ID_BASE},
        {"node-id", required_argument, NULL, OPT_NODE_ID},
        {"plant-node", required_argument, NULL, OPT_PLANT_NODE},
        {"reorder", required_argument, NULL, OPT_REORDER},
        {"max-hold", required_argument, NULL, OPT_MAX_HOLD},
        {"gap-timeout", required_argument, NULL, OPT_GAP_TIMEOUT},
        {"lambda", required_argument, NULL, OPT_LAMBDA},
        {"p0", required_argument, NULL, OPT_P0},
        {"trace-max", required_argument, NULL, OPT_TRACE_MAX},
        {"nk", required_argument, NULL, OPT_NK},
        {"t-start", required_argument, NULL, OPT_T_START},
        {"t-s", required_argument, NULL, OPT_T_S},
        {"input-limit", required_argument, NULL, OPT_INPUT_LIMIT},
        {"rls-form", required_argument, NULL, OPT_RLS_FORM},
        {"detect-from", required_argument, NULL, OPT_DETECT_FROM},
        {"det", required_argument, NULL, OPT_DET},
        {"theta0", required_argument, NULL, OPT_THETA0},
        {"ft", no_argument, NULL, OPT_FT},
        {"sigma", no_argument, NULL, OPT_SIGMA},
        {"sigma-level", required_argument, NULL, OPT_SIGMA_LEVEL},
        FW_INNOV_LONG_OPTIONS,
        {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    tvid_node_config_t cfg;
    const char *bus = "pipe";
    double t_start;
    double t_s;
    double detect_from;
    double p0;
    double trace_max = -1.0; /* < 0: libtvid's default for p0 (tvid_rls_trace_max_default) */
    bool quiet = false;
    det_spec_t dets[TVID_DETECTORS_MAX];
    uint32_t n_det = 0U;
    bool det_given = false;
    char bad[DET_SPEC_MAX];
    det_parse_t det_rc = DET_OK;
    uint32_t u32 = 0U;
    double v = 0.0;
    int opt;
    fw_innov_t innov;
    fw_innov_init(&innov);

    tvid_node_config_default(&cfg);
    /* The options given in seconds start from libtvid's defaults, never a second copy of them. */
    t_s = (double)cfg.pipeline.t_s;
    t_start = (double)cfg.pipeline.rls.start_sample * t_s;
    detect_from = (double)cfg.pipeline.detect_start * t_s;
    p0 = (double)cfg.pipeline.rls.p0;
    while ((opt = getopt_long(argc, argv, "qh", opts, NULL)) != -1)
    {
        if (fw_innov_is_option(opt))
        {
            const int rc = fw_innov_option(&innov, opt, optarg);
            if (rc != 0)
            {
                return rc;
            }
            continue;
        }
        switch (opt)
        {
        case OPT_BUS:
            bus = optarg;
            break;
        case OPT_FT:
            cfg.ft = true;
            break;
        case OPT_SIGMA:
            cfg.pipeline.sigma.enabled = true;
            break;
        case OPT_SIGMA_LEVEL:
            if ((fw_parse_real(optarg, &v) != 0) || !(v > 0.0) || (v > 1e30))
            {
                return fw_usage_error("--sigma-level: need a number > 0, got '%s'", optarg);
            }
            cfg.pipeline.sigma.enabled = true;
            for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
            {
                cfg.pipeline.sigma.level[i] = (tvid_real_t)v;
            }
            break;
        case OPT_ID_BASE:
            if ((fw_parse_u32(optarg, 0x7FFUL, &u32) != 0) || (tvid_can_base_check(u32) != TVID_CAN_OK))
            {
                return fw_usage_error("--id-base: need 0..2026 (base + 21 must be an 11-bit identifier), got '%s'", optarg);
            }
            cfg.id_base = u32;
            break;
        case OPT_NODE_ID:
        case OPT_PLANT_NODE:
            if (fw_parse_u32(optarg, 255UL, &u32) != 0)
            {
                return fw_usage_error("node-id: need 0..255, got '%s'", optarg);
            }
            if (opt == OPT_NODE_ID)
            {
                cfg.node_id = (uint8_t)u32;
            }
            else
            {
                cfg.plant_node = (uint8_t)u32;
            }
            break;
        case OPT_REORDER:
            if (fw_parse_u32(optarg, TVID_NODE_REORDER_MAX, &cfg.reorder) != 0)
            {
                return fw_usage_error("--reorder: need 0..16, got '%s'", optarg);
            }
            break;
        case OPT_MAX_HOLD:
            if (fw_parse_u32(optarg, TVID_NODE_HOLD_MAX, &cfg.max_hold) != 0)
            {
                return fw_usage_error("--max-hold: need 0..100, got '%s'", optarg);
            }
            break;
        case OPT_GAP_TIMEOUT:
            if ((fw_parse_real(optarg, &v) != 0) || (v < 0.0) || (v > 1e6))
            {
                return fw_usage_error("--gap-timeout: need seconds >= 0, got '%s'", optarg);
            }
            cfg.gap_timeout_us = (uint64_t)llround(v * 1e6);
            break;
        case OPT_LAMBDA:
            if (fw_parse_real(optarg, &v) != 0)
            {
                return fw_usage_error("--lambda: not a number: '%s'", optarg);
            }
            cfg.pipeline.rls.lambda = (tvid_real_t)v;
            break;
        case OPT_P0:
            if (fw_parse_real(optarg, &p0) != 0)
            {
                return fw_usage_error("--p0: not a number: '%s'", optarg);
            }
            break;
        case OPT_TRACE_MAX:
            if (fw_parse_real(optarg, &trace_max) != 0)
            {
                return fw_usage_error("--trace-max: not a number: '%s'", optarg);
            }
            break;
        case OPT_NK:
            if (fw_parse_u32(optarg, 0xFFFFFFFFUL, &cfg.pipeline.rls.nk) != 0)
            {
                return fw_usage_error("--nk: not a count: '%s'", optarg);
            }
            break;
        case OPT_T_START:
            if (fw_parse_real(optarg, &t_start) != 0)
            {
                return fw_usage_error("--t-start: not a number: '%s'", optarg);
            }
            break;
        case OPT_T_S:
            if ((fw_parse_real(optarg, &t_s) != 0) || !(t_s > 0.0))
            {
                return fw_usage_error("--t-s: need seconds > 0, got '%s'", optarg);
            }
            break;
        case OPT_INPUT_LIMIT:
            if (fw_parse_real(optarg, &v) != 0)
            {
                return fw_usage_error("--input-limit: not a number: '%s'", optarg);
            }
            cfg.pipeline.rls.input_limit = (tvid_real_t)v;
            break;
        case OPT_RLS_FORM: /* not given: tvid_rls_config_default()'s, TVID_RLS_FORM_DEFAULT */
            if (strcmp(optarg, "conventional") == 0)
            {
                cfg.pipeline.rls.form = TVID_RLS_FORM_CONVENTIONAL;
            }
            else if (strcmp(optarg, "ud") == 0)
            {
#if TVID_WITH_RLS_UD
                cfg.pipeline.rls.form = TVID_RLS_FORM_UD;
#else
                return fw_usage_error("--rls-form '%s': this libtvid is built without the UD form (TVID_RLS_UD=OFF)",
                                   optarg);
#endif
            }
            else
            {
                return fw_usage_error("--rls-form: need conventional or ud, got '%s'", optarg);
            }
            break;
        case OPT_DETECT_FROM:
            if (fw_parse_real(optarg, &detect_from) != 0)
            {
                return fw_usage_error("--detect-from: not a number: '%s'", optarg);
            }
            break;
        case OPT_DET:
            det_given = true;
            if (strcmp(optarg, "none") == 0)
            {
                break;
            }
            if (n_det >= (uint32_t)TVID_DETECTORS_MAX)
            {
                return fw_usage_error("--det: too many detectors (TVID_DETECTORS_MAX), at '%s'", optarg);
            }
            det_rc = parse_det(optarg, &dets[n_det], bad);
            if (det_rc != DET_OK)
            {
                return det_parse_error(det_rc, optarg, bad);
            }
            n_det++;
            break;
        case OPT_THETA0:
            if (parse_theta0(optarg, cfg.pipeline.rls.theta0) != 0)
            {
                return fw_usage_error("--theta0: need four numbers A1,A2,B0,B1, got '%s'", optarg);
            }
            break;
        case 'q':
            quiet = true;
            break;
        case 'h':
            (void)fputs(usage_head, stdout);
            (void)fputs(fw_innov_usage_text, stdout);
            (void)fputs(usage_tail, stdout);
            return 0;
        default:
            (void)fprintf(stderr, "Try 'tvid-fw --help'.\n");
            return 2;
        }
    }
    if (optind < argc)
    {
        return fw_usage_error("unexpected argument '%s'", argv[optind]);
    }

    /* Seconds -> samples exactly as tvid.Config does. */
    cfg.pipeline.t_s = (tvid_real_t)t_s;
    cfg.pipeline.rls.p0 = (tvid_real_t)p0;
    cfg.pipeline.rls.trace_max =
        (trace_max < 0.0) ? tvid_rls_trace_max_default(cfg.pipeline.rls.p0) : (tvid_real_t)trace_max;
    if ((fw_seconds_to_samples(t_start, t_s, &cfg.pipeline.rls.start_sample) != 0) ||
        (fw_seconds_to_samples(detect_from, t_s, &cfg.pipeline.detect_start) != 0))
    {
        return fw_usage_error("%s", "--t-start / --detect-from: need seconds >= 0");
    }
    if (det_given)
    {
        cfg.pipeline.n_detectors = n_det;
        for (uint32_t i = 0U; i < n_det; i++)
        {
            cfg.pipeline.det_param[i] = dets[i].param;
            cfg.pipeline.det[i] = dets[i].cfg;
            cfg.pipeline.det_gate[i] = (tvid_real_t)dets[i].gate;
            if (dets[i].gate > 0.0)
            {
                cfg.pipeline.sigma.enabled = true; /* a gate needs the uncertainty */
            }
            if (fw_seconds_to_samples(dets[i].dT, t_s, &cfg.pipeline.det[i].dwell) != 0)
            {
                return fw_usage_error("%s", "--det: dT must be >= 0");
            }
            if (!(dets[i].gate >= 0.0))
            {
                return fw_usage_error("--det '%s': gate must be >= 0 (0: off)", dets[i].spec);
            }
            /* The check tvid_pipeline_init applies to each detector: tvid.Pipeline refuses the same. */
            if (tvid_detect_config_check(&cfg.pipeline.det[i]) != TVID_OK)
            {
                return fw_usage_error(DET_REFUSED, dets[i].spec);
            }
        }
    }

    const int innov_rc = fw_innov_apply(&innov, &cfg.pipeline);
    if (innov_rc != 0)
    {
        return innov_rc;
    }

    port_t port;
    sink_t sink = {&port, false};
    if (tvid_node_init(&node, &cfg, emit, &sink) != TVID_OK)
    {
        return fw_usage_error("%s", "invalid configuration (tvid_pipeline_init refused it)");
    }
    const bool pipe_bus = strcmp(bus, "pipe") == 0;
    if (pipe_bus)
    {
        (void)port_pipe_open(&port, STDIN_FILENO, STDOUT_FILENO);
    }
    else if (port_socketcan_open(&port, bus, tvid_can_id(cfg.id_base, TVID_CAN_MSG_E),
                                 tvid_can_id(cfg.id_base, TVID_CAN_MSG_U), cfg.ft,
                                 tvid_can_id(cfg.id_base, TVID_CAN_MSG_FT)) != 0)
    {
        return 1;
    }

    struct sigaction sa;
    (void)memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal; /* no SA_RESTART: a blocking call returns EINTR */
    (void)sigemptyset(&sa.sa_mask);
    (void)sigaction(SIGINT, &sa, NULL);
    (void)sigaction(SIGTERM, &sa, NULL);
    sa.sa_handler = SIG_IGN;
    (void)sigaction(SIGPIPE, &sa, NULL); /* a closed stdout is seen as EPIPE */

    if (!quiet)
    {
        (void)fprintf(stderr,
                      "tvid-fw: bus %s, id-base %u (e 0x%03X, u 0x%03X, outputs 0x%03X..0x%03X), "
                      "node-id %u, plant node %u, %u detector(s), reorder %u, max-hold %u\n",
                      bus, (unsigned)cfg.id_base, (unsigned)tvid_can_id(cfg.id_base, TVID_CAN_MSG_E),
                      (unsigned)tvid_can_id(cfg.id_base, TVID_CAN_MSG_U),
                      (unsigned)tvid_can_id(cfg.id_base, TVID_CAN_MSG_KE),
                      (unsigned)tvid_can_id(cfg.id_base, TVID_CAN_MSG_HEALTH), (unsigned)cfg.node_id,
                      (unsigned)cfg.plant_node, (unsigned)cfg.pipeline.n_detectors,
                      (unsigned)cfg.reorder, (unsigned)cfg.max_hold);
        (void)fprintf(stderr, "tvid-fw: %s libtvid, %s covariance update\n", TVID_REAL_FLOAT ? "float" : "double",
                      (cfg.pipeline.rls.form == TVID_RLS_FORM_UD) ? "UD" : "conventional");
        if (cfg.pipeline.innov_enabled)
        {
            (void)fprintf(stderr,
                          "tvid-fw: innovation detector on, %u direction(s), threshold %g, dwell %u samples: "
                          "T 0x%03X, verdict 0x%03X\n",
                          (unsigned)cfg.pipeline.innov.n_dirs, (double)cfg.pipeline.innov.threshold,
                          (unsigned)cfg.pipeline.innov.dwell, (unsigned)tvid_can_id(cfg.id_base, TVID_CAN_MSG_INNOV),
                          (unsigned)tvid_can_id(cfg.id_base, TVID_CAN_MSG_VERDICT));
        }
        if (cfg.pipeline.retrieve_every > 1U)
        {
            (void)fprintf(stderr, "tvid-fw: retrieval on every %u-th estimating sample (not valid between)\n",
                          (unsigned)cfg.pipeline.retrieve_every);
        }
        if (cfg.ft)
        {
            (void)fprintf(stderr, "tvid-fw: expecting ft (0x%03X): a sample is e, u and ft\n",
                          (unsigned)tvid_can_id(cfg.id_base, TVID_CAN_MSG_FT));
        }
    }

    int status = 0;
    while ((stop_signal == 0) && !sink.gone)
    {
        tvid_can_frame_t f;
        uint64_t t_us = 0U;
        const port_rc_t rc = port.recv(&port, &f, &t_us);
        if (rc == PORT_FRAME)
        {
            tvid_node_rx(&node, &f, t_us);
        }
        else if (rc == PORT_EOF)
        {
            break;
        }
        else if (rc == PORT_ERROR)
        {
            status = 1;
            break;
        }
        else
        {
            /* PORT_AGAIN: look at the stop flag */
        }
    }
    /* End of input or stop: the complete samples still waiting in the reorder window are
     * processed (their bursts sent), the missing ones before them counted as lost. */
    tvid_node_finish(&node);
    if (stop_signal != 0)
    {
        (void)fprintf(stderr, "tvid-fw: stopped by signal %d\n", (int)stop_signal);
    }
    if (sink.gone)
    {
        (void)fprintf(stderr, "tvid-fw: output closed, stopping\n");
    }
    print_counters(&node, &port);
    port.close(&port);
    return status;
}
