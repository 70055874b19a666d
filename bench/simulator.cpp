// bench/simulator: how fast the simulator runs the registry's policies, printed as JSON lines:
// one per (policy, P, tiling) with the simulated makespan and the wall time the simulation
// took, then a total. Issue goal: the six policies x P in {1, 2, 4, ..., 1024} x three
// tilings on one profile in under 10 s. Nothing is asserted.
//   bench_simulator --profile PROFILE.json [--tilings 8x8,16x16,32x32] [--max-threads 1024]
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "parz/analysis/metrics.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"

using namespace parz;
using json = nlohmann::json;

int main(int argc, char** argv) {
  CLI::App app{"bench_simulator: wall time of simulated policy runs (JSON lines)"};
  std::string profile_path, tilings = "8x8,16x16,32x32";
  int max_threads = 1024;
  app.add_option("--profile", profile_path, "a PROFILE.json from `parzsweep profile`")->required();
  app.add_option("--tilings", tilings, "tile grids by count, comma-separated");
  app.add_option("--max-threads", max_threads, "P doubles from 1 up to this")->check(CLI::Range(1, 1024));
  CLI11_PARSE(app, argc, argv);
  std::ifstream in(profile_path);
  if (!in) {
    std::fprintf(stderr, "bench_simulator: cannot open %s\n", profile_path.c_str());
    return 1;
  }
  const auto profile = analysis::Profile::from_json(json::parse(in));
  std::vector<sched::TileSpec> specs;
  for (std::size_t pos = 0; pos <= tilings.size();) {
    const std::size_t c = tilings.find(',', pos);
    specs.push_back(sched::TileSpec::parse(tilings.substr(pos, c == std::string::npos ? std::string::npos : c - pos),
                                           sched::TileSpec::Kind::count));
    if (c == std::string::npos) break;
    pos = c + 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  int runs = 0;
  std::uint64_t tasks = 0;
  for (const auto& name : policies::builtin_registry().names())
    for (const auto& spec : specs) {
      const auto tiles = sched::make_tiles(profile.width, profile.height, spec);
      for (int p = 1; p <= max_threads; p *= 2) {
        auto policy = policies::builtin_registry().create(name);
        const auto t1 = std::chrono::steady_clock::now();
        const auto trace = analysis::simulate(*policy, profile, tiles, p);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
        const auto m = analysis::frame_metrics(trace);
        tasks += m.tasks;
        ++runs;
        std::printf("%s\n", json{{"bench", "simulate"},
                                 {"policy", name},
                                 {"threads", p},
                                 {"tiles", spec.str()},
                                 {"tasks", m.tasks},
                                 {"makespan_s", m.makespan_s},
                                 {"makespan_over_lb", m.makespan_over_lb},
                                 {"wall_s", wall}}
                                .dump()
                                .c_str());
      }
    }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "%s\n",
      json{
          {"bench", "simulate_total"}, {"profile", profile.source}, {"runs", runs}, {"tasks", tasks}, {"wall_s", total}}
          .dump()
          .c_str());
  return 0;
}
