/*
 * make_plan OUT: writes a valid plan file (the paper's path, synthesised by
 * the core, 200 samples) for wmr-cmd's `run` in tests/svc/test_wmr_cmd_e2e.py.
 */
#include <stdio.h>
#include <stdlib.h>

#include "wmr/config.h"
#include "wmr/plan_file.h"
#include "wmr/plan_synth.h"

#define SAMPLES 200u

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: make_plan OUT\n");
        return 2;
    }
    static wmr_plan_sample storage[SAMPLES];
    static uint8_t bytes[152u + 208u * SAMPLES + 4u];
    wmr_params p;
    wmr_config_defaults(&p);
    wmr_synth_spec spec;
    wmr_synth_paper_spec(&spec, SAMPLES);
    wmr_plan plan;
    char err[512];
    if (wmr_synth_plan(&p, &spec, storage, SAMPLES, &plan, err, sizeof err) != 0) {
        fprintf(stderr, "make_plan: %s\n", err);
        return 1;
    }
    const long n = wmr_plan_serialize(&plan.header, plan.samples, bytes, sizeof bytes);
    if (n < 0 || wmr_write_file_atomic(argv[1], bytes, (size_t)n, err, sizeof err) != 0) {
        fprintf(stderr, "make_plan: %s: %s\n", argv[1], n < 0 ? "serialize failed" : err);
        return 1;
    }
    return 0;
}
