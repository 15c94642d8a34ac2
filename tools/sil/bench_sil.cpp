/* bench_sil: speed of the in-process SIL of scenario 1 (no load, the paper's
 * path, default noise and 5 % uncertainty) against real time. Not a timed
 * test: it prints figures, the speed-up last.
 *
 *     bench_sil [--plan PLAN] [--config C] [--repeat N]
 *
 * PLAN defaults to builtin:paper (the firmware's synthesised paper plan);
 * tools/sil/run-experiments passes the planner's scenario-1 plan. */
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <unistd.h>

#include "sil.hpp"

int main(int argc, char **argv)
{
    wmr::sil::Options opt;
    opt.plan = "builtin:paper";
    int repeat = 5;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--plan") {
            opt.plan = argv[i + 1];
        } else if (a == "--config") {
            opt.config = argv[i + 1];
        } else if (a == "--repeat") {
            repeat = std::max(1, static_cast<int>(std::strtol(argv[i + 1], nullptr, 10)));
        } else {
            std::fprintf(stderr, "bench_sil: unknown option '%s'\n", argv[i]);
            return 2;
        }
    }
    std::vector<double> wall, cpu;
    wmr::sil::Summary s;
    for (int r = 0; r < repeat; ++r) {
        std::string err;
        if (wmr::sil::run(opt, &s, nullptr, &err) != 0) {
            std::fprintf(stderr, "bench_sil: %s\n", err.c_str());
            return 1;
        }
        wall.push_back(s.loop_wall_s);
        cpu.push_back(s.loop_cpu_s);
    }
    std::sort(wall.begin(), wall.end());
    std::sort(cpu.begin(), cpu.end());
    const double sim_s = static_cast<double>(s.cycles) * s.dt_s;
    const double median = wall[wall.size() / 2];
    std::printf("plan %s, mode %s, seed %llu\n", opt.plan.c_str(), s.mode.c_str(),
                static_cast<unsigned long long>(s.seed));
    std::printf("simulated time per run     %.3f s (%llu cycles of %.3f ms, %d plant steps each, %s plant)\n", sim_s,
                static_cast<unsigned long long>(s.cycles), s.dt_s * 1e3, opt.substeps,
                opt.slipping ? "slipping" : "rolling");
    std::printf("wall time per run (loop)   min %.4f s, median %.4f s, max %.4f s (%d runs)\n", wall.front(), median,
                wall.back(), repeat);
    std::printf("CPU time per run (loop)    min %.4f s, median %.4f s (thread CPU time)\n", cpu.front(),
                cpu[cpu.size() / 2]);
    std::printf("per control cycle          %.0f ns wall, %.0f ns CPU (step + plant)\n",
                median / static_cast<double>(s.cycles) * 1e9,
                cpu[cpu.size() / 2] / static_cast<double>(s.cycles) * 1e9);
    double load1 = -1.0;
    if (FILE *f = std::fopen("/proc/loadavg", "r")) {
        if (std::fscanf(f, "%lf", &load1) != 1) { // NOLINT(cert-err34-c): /proc/loadavg, kernel-written, count checked
            load1 = -1.0;
        }
        std::fclose(f);
    }
    std::printf("final position error       %.4f m\n", s.final_position_error_m);
    std::printf("speed-up by wall time      best %.0fx, median %.0fx (load average %.2f on %ld cores: the wall\n"
                "                           clock also counts other jobs' time on a shared machine)\n",
                sim_s / wall.front(), sim_s / median, load1, sysconf(_SC_NPROCESSORS_ONLN));
    std::printf("speed-up over real time    %.0fx (simulated time / thread CPU time of the loop, median)\n",
                sim_s / cpu[cpu.size() / 2]);
    return 0;
}
