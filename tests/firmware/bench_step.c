/*
 * bench_step: cost of one wmr_step() call, and heap allocations while stepping.
 *
 * A closed-loop run of the paper's path (synthesised plan, ideal plant) is
 * recorded once per mode; the recorded inputs are then replayed through a
 * fresh state (deterministic: the same cycles), and only the replay is timed.
 * malloc/calloc/realloc/free are wrapped at link time (-Wl,--wrap) and
 * counted during the replay: it must be 0.
 *
 *   bench_step              figures for every mode; key figure (ns/step, online) last
 *   bench_step --check      the same, exit status 1 if any allocation happened (CTest)
 *   bench_step --callgrind [MODE]  one replay of MODE (default online) only, for
 *     valgrind --tool=callgrind --toggle-collect=bench_measured_steps bench_step --callgrind [MODE]
 *   instructions per step = the reported Ir total / the printed step count.
 *   --config FILE (first)   the robot of FILE instead of the built-in Table 1, e.g.
 *     config/weak.ini, whose motor line binds (the guard's line rows run).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hal_ideal.h"
#include "wmr/config.h"
#include "wmr/plan_synth.h"
#include "wmr/step.h"

/* ---- allocation counting ---------------------------------------------------- */

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t m);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t m);
void *__wrap_realloc(void *p, size_t n);
void __wrap_free(void *p);

static volatile uint64_t g_allocs;

void *__wrap_malloc(size_t n)
{
    g_allocs++;
    return __real_malloc(n);
}
void *__wrap_calloc(size_t n, size_t m)
{
    g_allocs++;
    return __real_calloc(n, m);
}
void *__wrap_realloc(void *p, size_t n)
{
    g_allocs++;
    return __real_realloc(p, n);
}
void __wrap_free(void *p)
{
    if (p != NULL) {
        g_allocs++;
    }
    __real_free(p);
}

/* ---- recording and replay ------------------------------------------------------ */

#define SAMPLES   4001u
#define MAX_STEPS 40000u

static wmr_plan_sample g_samples[SAMPLES];
static wmr_step_inputs g_inputs[MAX_STEPS];
static wmr_step_outputs g_out;
static wmr_step_state g_state;

static uint32_t record(const wmr_step_config *cfg)
{
    char err[256];
    if (wmr_step_init(&g_state, cfg, err, sizeof err) != 0) {
        fprintf(stderr, "bench_step: %s\n", err);
        return 0;
    }
    wmr_hal_ideal plant;
    const double dt = 1.0 / cfg->params.loop.rate_hz;
    wmr_hal_ideal_init(&plant, &cfg->params, cfg->plan.header.start_pose, dt);
    const wmr_hal_ops *ops = wmr_hal_ideal_ops();
    ops->start(&plant, &cfg->params);
    uint32_t n = 0;
    for (; n < MAX_STEPS; ++n) {
        wmr_hal_feedback fb;
        ops->read(&plant, &fb, 0);
        wmr_step_inputs *in = &g_inputs[n];
        memset(in, 0, sizeof *in);
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            in->position_counts[i] = fb.position_counts[i];
            in->velocity_counts_s[i] = fb.velocity_counts_s[i];
        }
        in->velocity_valid = fb.velocity_valid;
        in->fresh_mask = fb.fresh_mask;
        in->command = (n == 1u) ? WMR_CMD_START : WMR_CMD_NONE;
        wmr_step(&g_state, cfg, in, dt, &g_out);
        wmr_hal_command cmd = {{g_out.torque_nm[0], g_out.torque_nm[1]}, g_out.quick_stop};
        ops->write(&plant, &cmd);
        if (g_out.run_state == WMR_RUN_DONE || g_out.run_state == WMR_RUN_FAULT) {
            return n + 1u;
        }
    }
    return n;
}

/* The measured part: nothing but the steps (callgrind collects only here). */
__attribute__((noinline)) void bench_measured_steps(const wmr_step_config *cfg, uint32_t n);
__attribute__((noinline)) void bench_measured_steps(const wmr_step_config *cfg, uint32_t n)
{
    const double dt = 1.0 / cfg->params.loop.rate_hz;
    for (uint32_t k = 0; k < n; ++k) {
        wmr_step(&g_state, cfg, &g_inputs[k], dt, &g_out);
    }
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* --config FILE before the other arguments: 0, or 2 on a bad file. */
static int load_params(int *argc, char ***argv, wmr_params *p)
{
    wmr_config_defaults(p);
    if (*argc > 2 && strcmp((*argv)[1], "--config") == 0) {
        char err[256];
        if (wmr_config_load((*argv)[2], p, err, sizeof err) != 0) {
            fprintf(stderr, "bench_step: %s\n", err);
            return 2;
        }
        *argc -= 2;
        (*argv)[2] = (*argv)[0];
        *argv += 2;
    }
    return 0;
}

int main(int argc, char **argv)
{
    wmr_params p;
    if (load_params(&argc, &argv, &p) != 0) {
        return 2;
    }
    const int check = argc > 1 && strcmp(argv[1], "--check") == 0;
    const int callgrind = argc > 1 && strcmp(argv[1], "--callgrind") == 0;
    {
        /* the counter itself can fail: a malloc here must be seen */
        const uint64_t a0 = g_allocs;
        void *probe = malloc(16);
        free(probe);
        if (g_allocs - a0 != 2u) {
            fprintf(stderr, "bench_step: allocation wrapping is not active\n");
            return 1;
        }
    }
    wmr_synth_spec spec;
    wmr_synth_paper_spec(&spec, SAMPLES);
    wmr_plan plan;
    char err[256];
    if (wmr_synth_plan(&p, &spec, g_samples, SAMPLES, &plan, err, sizeof err) != 0) {
        fprintf(stderr, "bench_step: %s\n", err);
        return 2;
    }
    const wmr_scaling_mode modes[] = {WMR_SCALING_OFF, WMR_SCALING_PAPER, WMR_SCALING_TIME_OPTIMAL, WMR_SCALING_ONLINE};
    uint64_t total_allocs = 0;
    double ns_online = 0.0;
    for (size_t m = 0; m < sizeof modes / sizeof modes[0]; ++m) {
        if (callgrind && strcmp(wmr_scaling_mode_name(modes[m]), argc > 2 ? argv[2] : "online") != 0) {
            continue;
        }
        wmr_step_config cfg;
        wmr_step_config_defaults(&cfg, &p, &plan);
        cfg.mode = modes[m];
        const uint32_t n = record(&cfg);
        if (n == 0u) {
            return 2;
        }
        const int reps = callgrind ? 1 : 20;
        double best = HUGE_VAL;
        uint64_t allocs = 0;
        for (int r = 0; r < reps; ++r) {
            (void)wmr_step_init(&g_state, &cfg, err, sizeof err);
            const uint64_t a0 = g_allocs;
            const double t0 = now_s();
            bench_measured_steps(&cfg, n);
            const double t1 = now_s();
            allocs += g_allocs - a0;
            best = fmin(best, (t1 - t0) / (double)n);
        }
        total_allocs += allocs;
        printf("mode %-12s: %u steps per run (%.2f s of robot time), best of %d runs %.1f ns/step, "
               "heap allocations while stepping %llu\n",
               wmr_scaling_mode_name(modes[m]), n, (double)n / p.loop.rate_hz, reps, 1e9 * best,
               (unsigned long long)allocs);
        if (modes[m] == WMR_SCALING_ONLINE) {
            ns_online = 1e9 * best;
        }
    }
    printf("state %zu bytes, config %zu bytes, outputs %zu bytes\n", sizeof(wmr_step_state), sizeof(wmr_step_config),
           sizeof(wmr_step_outputs));
    printf("heap allocations while stepping, all modes: %llu\n", (unsigned long long)total_allocs);
    printf("ns per step (online mode): %.1f\n", ns_online);
    if (check && total_allocs != 0u) {
        fprintf(stderr, "bench_step: FAIL: %llu heap allocations while stepping\n", (unsigned long long)total_allocs);
        return 1;
    }
    return 0;
}
