// How far parzsweep's cost model and simulator hold on renderers they were not built on: the
// Mandelbrot and the sleeping renderer (its estimates proportional, nonlinear or absent), through
// the installed package alone. For each renderer it measures a profile (the model is chosen on
// its held-out probes), validates it on the tilings of `parzsweep profile --validate`, and, for
// the sleeping renderer, runs every policy for real with P sleeping threads (P up to 64 on any
// machine: a sleeping thread needs no core) against the simulator on that profile. JSON lines
// on stdout (one per validation tiling, per real-vs-simulated case, and a summary per renderer),
// a table on stderr. docs/simulator.md "Renderers the model was not fitted on" holds its table.
//   foreign_model [--renderers mandelbrot,sleep-proportional,sleep-nonlinear,sleep-none]
//                 [--threads 1,2,4,8,16,32,64] [--frame-ms 400] [--repeat 3] [--no-real]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>
#if defined(__linux__)
#include <sched.h>
#endif

#include "mandelbrot_renderer.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/profile.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "sleeping_renderer.hpp"

using namespace parz;
using json = nlohmann::json;

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  for (std::size_t pos = 0; pos <= s.size();) {
    const std::size_t c = s.find(',', pos);
    out.push_back(s.substr(pos, c == std::string::npos ? std::string::npos : c - pos));
    if (c == std::string::npos) break;
    pos = c + 1;
  }
  return out;
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(
      stderr,
      "foreign_model: %s\nusage: foreign_model [--renderers mandelbrot,sleep-proportional,sleep-nonlinear,sleep-none] "
      "[--threads 1,2,4,8,16,32,64] [--frame-ms 400] [--repeat 3] [--no-real]\n",
      why);
  std::exit(2);
}

/// The cores this process may run on (its affinity mask, as under taskset), not the machine's.
int usable_cores() {
#if defined(__linux__)
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
#endif
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

/// Pins the calling thread to one core it may use (the last) while alive, as `taskset -c`
/// pins `parzsweep profile`: single-thread timings that migrate between cores read noisier
/// (the Mandelbrot validated at 17.5% median unpinned, 2.5% pinned). Restored before any
/// executor starts threads, which would inherit it.
class PinnedToOneCore {
 public:
  PinnedToOneCore() {
#if defined(__linux__)
    if (sched_getaffinity(0, sizeof old_, &old_) != 0) return;
    int last = -1;
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &old_)) last = c;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(last, &one);
    pinned_ = last >= 0 && sched_setaffinity(0, sizeof one, &one) == 0;
#endif
  }
  ~PinnedToOneCore() {
#if defined(__linux__)
    if (pinned_) sched_setaffinity(0, sizeof old_, &old_);
#endif
  }
  PinnedToOneCore(const PinnedToOneCore&) = delete;
  PinnedToOneCore& operator=(const PinnedToOneCore&) = delete;

 private:
#if defined(__linux__)
  cpu_set_t old_{};
#endif
  bool pinned_ = false;
};

double median(const std::vector<double>& v) { return analysis::quantile(v, 0.5); }

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> renderers = {"mandelbrot", "sleep-proportional", "sleep-nonlinear", "sleep-none"};
  std::vector<int> threads = {1, 2, 4, 8, 16, 32, 64};
  double frame_ms = 400;
  int repeat = 3;
  bool real = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value after " + a).c_str());
      return argv[++i];
    };
    if (a == "--renderers") renderers = split(value());
    else if (a == "--threads") {
      threads.clear();
      for (const auto& t : split(value())) {
        const int p = std::atoi(t.c_str());
        if (p < 1 || p > analysis::kMaxEmulatedThreads) usage(("--threads: '" + t + "' is not in 1..256").c_str());
        threads.push_back(p);
      }
    } else if (a == "--frame-ms") {
      frame_ms = std::atof(value().c_str());
      if (!(frame_ms >= 1 && frame_ms <= 1e5)) usage("--frame-ms must be in 1..100000");
    } else if (a == "--repeat") {
      repeat = std::atoi(value().c_str());
      if (repeat < 1 || repeat > 100) usage("--repeat must be in 1..100");
    } else if (a == "--no-real") real = false;
    else if (a == "--help" || a == "-h") usage("help");
    else usage(("unknown argument '" + a + "'").c_str());
  }
  const int w = 256, h = 256;
  const auto tiles = sched::make_tiles(w, h, sched::TileSpec::by_count(16, 16));
  const auto& registry = policies::builtin_registry();
  const int cores = usable_cores();
  std::fprintf(stderr, "%-20s %-9s %9s %9s %12s %12s %6s\n", "renderer", "model", "val med", "val p90", "sim |err| med",
               "sim |err| max", "cases");
  for (const auto& name : renderers) {
    std::unique_ptr<sched::TileRenderer> r;
    bool sleeps = true;
    if (name == "mandelbrot") r = std::make_unique<parz_example::Mandelbrot>(w, h), sleeps = false;
    else if (name == "sleep-proportional")
      r = std::make_unique<parz_example::SleepingRenderer>(w, h, frame_ms / 1e3, parz_example::Estimates::proportional);
    else if (name == "sleep-nonlinear")
      r = std::make_unique<parz_example::SleepingRenderer>(w, h, frame_ms / 1e3, parz_example::Estimates::nonlinear);
    else if (name == "sleep-none")
      r = std::make_unique<parz_example::SleepingRenderer>(w, h, frame_ms / 1e3, parz_example::Estimates::none);
    else usage(("unknown renderer '" + name + "'").c_str());
    analysis::ProfileOptions po;
    po.repeat = 2;
    std::optional<PinnedToOneCore> pin(std::in_place);
    auto profile = analysis::measure_profile(*r, w, h, po);
    profile.source = name;
    profile.task_overhead_s = analysis::measure_task_overhead();
    const auto validation = analysis::validate_profile(profile, *r, analysis::validation_cases(w, h), 2);
    pin.reset();
    profile.sync = analysis::machine_sync();  // measured once, after the pin is gone
    json cands = json::array();
    for (const auto& c : profile.candidates)
      cands.push_back({{"kind", analysis::model_name(c.kind)}, {"score", c.score}});
    std::printf("%s\n", json{{"bench", "foreign_profile"},
                             {"renderer", name},
                             {"model", analysis::model_name(profile.kind)},
                             {"cell_call_s", profile.cell_call_s},
                             {"margin_px", profile.margin},
                             {"candidates", cands},
                             {"measure_s", profile.measure_s}}
                            .dump()
                            .c_str());
    double worst_med = 0, worst_p90 = 0;
    for (const auto& v : validation) {
      worst_med = std::max(worst_med, v.median_rel);
      worst_p90 = std::max(worst_p90, v.p90_rel);
      std::printf("%s\n", json{{"bench", "foreign_validate"},
                               {"renderer", name},
                               {"tiling", v.name},
                               {"tasks", v.tasks},
                               {"median_rel_err", v.median_rel},
                               {"p90_rel_err", v.p90_rel},
                               {"max_rel_err", v.max_rel}}
                              .dump()
                              .c_str());
    }
    std::vector<double> errs;
    if (real)
      for (const int p : threads) {
        if (!sleeps && p > cores) continue;  // a renderer that computes needs a core per thread
        sched::Executor ex(p);
        for (const auto& spec : registry.names()) {
          std::vector<double> real_s;
          for (int k = 0; k < repeat; ++k) {
            auto policy = registry.create(spec);
            real_s.push_back(analysis::frame_metrics(ex.run(*policy, *r, tiles)).makespan_s);
          }
          // the real runs are P sleeping threads on this machine's cores: the synchronisation
          // charged as measured at P (oversubscribed), and, beside it, not at all
          auto policy = registry.create(spec);
          analysis::SimOptions charged;
          charged.synchronisation = analysis::SyncCharge::oversubscribed;
          const double sim =
              analysis::frame_metrics(analysis::simulate(*policy, profile, tiles, p, charged)).makespan_s;
          analysis::SimOptions plain;
          plain.synchronisation = analysis::SyncCharge::off;
          auto again = registry.create(spec);
          const double sim_plain =
              analysis::frame_metrics(analysis::simulate(*again, profile, tiles, p, plain)).makespan_s;
          const double rm = median(real_s), err = sim / rm - 1;
          errs.push_back(std::abs(err));
          std::printf("%s\n", json{{"bench", "foreign_sim_vs_real"},
                                   {"renderer", name},
                                   {"policy", spec},
                                   {"threads", p},
                                   {"tiles", "16x16"},
                                   {"real_makespan_s", rm},
                                   {"simulated_makespan_s", sim},
                                   {"rel_err", err},
                                   {"simulated_unsynchronised_s", sim_plain},
                                   {"rel_err_unsynchronised", sim_plain / rm - 1}}
                                  .dump()
                                  .c_str());
        }
      }
    const double emax = errs.empty() ? 0 : *std::max_element(errs.begin(), errs.end());
    std::printf("%s\n", json{{"bench", "foreign_summary"},
                             {"renderer", name},
                             {"model", analysis::model_name(profile.kind)},
                             {"validation_worst_median", worst_med},
                             {"validation_worst_p90", worst_p90},
                             {"sim_abs_err_median", median(errs)},
                             {"sim_abs_err_max", emax},
                             {"cases", errs.size()}}
                            .dump()
                            .c_str());
    std::fprintf(stderr, "%-20s %-9s %8.1f%% %8.1f%% %11.1f%% %11.1f%% %6zu\n", name.c_str(),
                 analysis::model_name(profile.kind), 100 * worst_med, 100 * worst_p90, 100 * median(errs), 100 * emax,
                 errs.size());
    std::fflush(stdout);
  }
}
