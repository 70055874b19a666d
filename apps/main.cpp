// parzsweep: the command-line program. Thin by design: it parses arguments, calls the
// libraries, and turns their exceptions into one clear line on stderr and an exit code:
//   0 success, 1 bad input (file, scene, parameter), 2 usage error, 3 output not writable,
//   4 internal error.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include "parz/sweep/error.hpp"
#include "parz/sweep/generators.hpp"
#include "parz/sweep/volume_io.hpp"

namespace {

using namespace parz::sweep;

constexpr int kExitInput = 1;
constexpr int kExitUsage = 2;
constexpr int kExitOutput = 3;
constexpr int kExitInternal = 4;

void print_summary(const Volume& v) {
  std::printf("volume    %s\n", v.origin.c_str());
  std::printf("dims      %lld x %lld x %lld (%lld samples)\n", static_cast<long long>(v.nx()),
              static_cast<long long>(v.ny()), static_cast<long long>(v.nz()), static_cast<long long>(v.count()));
  std::printf("type      %s\n", std::string(to_string(v.type)).c_str());
  std::printf("spacing   %g %g %g\n", v.spacing[0], v.spacing[1], v.spacing[2]);
  std::printf("range     [%g, %g]\n", v.value_min, v.value_max);
  std::printf("nan/inf   %llu", static_cast<unsigned long long>(v.non_finite_count));
  if (v.non_finite_count) std::printf(" (first at index %lld)", static_cast<long long>(v.first_non_finite));
  std::printf("\n");
  const int bins = 16;
  const auto h = histogram(v, bins);
  std::uint64_t peak = 1;
  for (auto c : h) peak = std::max(peak, c);
  std::printf("histogram (%d bins over the range)\n", bins);
  const double w = (v.value_max - v.value_min) / bins;
  for (int b = 0; b < bins; ++b) {
    const int bar = static_cast<int>(40.0 * static_cast<double>(h[b]) / static_cast<double>(peak));
    std::printf("  %12g  %10llu  %s\n", v.value_min + b * w, static_cast<unsigned long long>(h[b]),
                std::string(static_cast<std::size_t>(bar), '#').c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "parzsweep: tiled RZSweep volume rendering under pluggable load-balancing policies.\n"
      "Exit codes: 0 ok, 1 bad input, 2 usage error, 3 output not writable, 4 internal error."};
  app.require_subcommand(1);

  std::string info_path;
  std::string non_finite = "reject";
  auto* info = app.add_subcommand("info", "Print a volume's dims, type, spacing, value range, histogram and NaN/Inf count");
  info->add_option("VOLUME", info_path, "a .nhdr/.nrrd file or a raw file named name_XxYxZ_type.raw")->required();
  info->add_option("--non-finite", non_finite, "NaN/Inf samples: reject (error) or transparent (count and continue)")
      ->check(CLI::IsMember({"reject", "transparent"}));

  std::string out_dir = "out";
  auto* demo = app.add_subcommand("demo", "The main job on the built-in generated default scene");
  demo->add_option("--out", out_dir, "directory for the demo's images");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitUsage;
  }

  try {
    if (*info) {
      LoadOptions opts;
      opts.non_finite = non_finite == "transparent" ? NonFinitePolicy::transparent : NonFinitePolicy::reject;
      print_summary(read_volume(info_path, opts));
    } else if (*demo) {
      const Volume v = gaussian_blobs({64, 64, 64});
      std::printf("parzsweep demo: built-in default scene (off-centre cluster of Gaussian blobs)\n");
      print_summary(v);
      std::printf("rendering is not built yet: the RZSweep kernel and the scheduling policies land in later issues.\n");
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "parzsweep: error: %s\n", e.what());
    return kExitInput;
  } catch (const OutputError& e) {
    std::fprintf(stderr, "parzsweep: error: %s\n", e.what());
    return kExitOutput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "parzsweep: internal error: %s\n", e.what());
    return kExitInternal;
  }
  return 0;
}
