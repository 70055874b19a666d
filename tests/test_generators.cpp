#include <catch2/catch.hpp>

#include <cmath>

#include "parz/base/error.hpp"
#include "parz/sweep/generators.hpp"

using namespace parz::sweep;

TEST_CASE("Marschner-Lobb has its known values", "[unit][generators]") {
  const Volume v = marschner_lobb({41, 41, 41});
  CHECK(v.dims == Dims{41, 41, 41});
  CHECK(v.type == VoxelType::float32);
  // origin (vertex 20): r = 0, z = 0 -> (1 + 0.25 * 2) / 2.5 = 0.6
  CHECK(v.at(20, 20, 20) == Approx(0.6).epsilon(1e-7));
  // top face centre z = +1: (1 - 1 + 0.25 * 2) / 2.5 = 0.2 ; bottom z = -1: (2 + 0.5) / 2.5 = 1
  CHECK(v.at(20, 20, 40) == Approx(0.2).epsilon(1e-6));
  CHECK(v.at(20, 20, 0) == Approx(1.0).epsilon(1e-7));
  CHECK(v.value_min >= 0.0);
  CHECK(v.value_max <= 1.0);
}

TEST_CASE("constant cube, checkerboard, shell and blobs", "[unit][generators]") {
  const Volume c = constant_cube({3, 4, 5}, 2.5);
  CHECK(c.count() == 60);
  CHECK(c.value_min == 2.5);
  CHECK(c.value_max == 2.5);

  const Volume k = checkerboard({4, 4, 4}, 2, 0.0, 1.0);
  CHECK(k.at(0, 0, 0) == 0.0f);
  CHECK(k.at(2, 0, 0) == 1.0f);
  CHECK(k.at(2, 2, 0) == 0.0f);
  CHECK(k.at(3, 3, 3) == 1.0f);

  const Volume s = spherical_shell({21, 21, 21}, 0.5, 0.2);
  CHECK(s.at(10, 10, 10) == 0.0f);                      // centre: r = 0, far from the shell
  CHECK(s.at(15, 10, 10) == Approx(1.0).margin(1e-6));  // r = 0.5 exactly on the shell

  const Volume b = gaussian_blobs({16, 16, 16}, {{{0.0, 0.0, 0.0}, 0.1, 2.0}});
  CHECK(b.at(0, 0, 0) == Approx(2.0));
  CHECK(b.at(15, 15, 15) < 1e-6);
  // the default cluster is off-centre: more mass in the low-x half than the high-x half
  const Volume d = gaussian_blobs({32, 32, 32});
  double low = 0, high = 0;
  for (std::int64_t kk = 0; kk < 32; ++kk)
    for (std::int64_t j = 0; j < 32; ++j)
      for (std::int64_t i = 0; i < 32; ++i) (i < 16 ? low : high) += d.at(i, j, kk);
  CHECK(low > 3 * high);
}

TEST_CASE("generators reject bad parameters", "[unit][generators][errors]") {
  CHECK_THROWS_AS(constant_cube({0, 4, 4}, 1.0), parz::InputError);
  CHECK_THROWS_AS(checkerboard({4, 4, 4}, 0), parz::InputError);
  CHECK_THROWS_AS(spherical_shell({4, 4, 4}, 0.5, 0.0), parz::InputError);
  CHECK_THROWS_AS(constant_cube({4, 4, 4}, std::nan("")), parz::InputError);
}
