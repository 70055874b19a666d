// The formats users arrive with: MetaImage, VTK XML ImageData and NIfTI, read
// from files written by VTK's and NiBabel's own writers (tests/data/formats, made by
// make_formats.py; rewritten fresh when python3-vtk9 and python3-nibabel are installed), their
// errors, and `convert` to NRRD.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "parz/base/error.hpp"
#include "parz/sweep/volume_io.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace parz;
using Catch::Matchers::Contains;

namespace {

const fs::path kShipped = fs::path(PARZ_SOURCE_DIR) / "tests" / "data" / "formats";

struct Expect {
  const char* file;
  sweep::VoxelType type;
  double slope = 1, inter = 0;
};
const std::vector<Expect> kFiles = {{"mha_uint8.mha", sweep::VoxelType::uint8},
                                    {"mha_int16_z.mha", sweep::VoxelType::int16},
                                    {"mhd_float.mhd", sweep::VoxelType::float32},
                                    {"mhd_uint16_z.mhd", sweep::VoxelType::uint16},
                                    {"vti_ascii.vti", sweep::VoxelType::float32},
                                    {"vti_binary.vti", sweep::VoxelType::int16},
                                    {"vti_binary_z.vti", sweep::VoxelType::uint16},
                                    {"vti_appended_raw.vti", sweep::VoxelType::uint8},
                                    {"vti_appended_raw_z.vti", sweep::VoxelType::float32},
                                    {"vti_appended_b64_z.vti", sweep::VoxelType::int16},
                                    {"nifti1_uint8.nii", sweep::VoxelType::uint8},
                                    {"nifti1_int16.nii.gz", sweep::VoxelType::int16},
                                    {"nifti2_float.nii", sweep::VoxelType::float32},
                                    {"nifti1_uint16.nii.gz", sweep::VoxelType::uint16},
                                    {"nifti1_scaled.nii", sweep::VoxelType::float32, 0.5, 1.0}};

// sample(i, j, k) = i + 5 j + 20 k on a 5x4x3 grid with spacing (0.5, 1, 2), as written
void check_grid(const sweep::Volume& v, const Expect& e) {
  INFO(e.file);
  REQUIRE(v.dims == std::array<std::int64_t, 3>{5, 4, 3});
  CHECK(v.spacing == std::array<double, 3>{0.5, 1.0, 2.0});
  CHECK(v.type == e.type);
  for (std::int64_t k = 0; k < 3; ++k)
    for (std::int64_t j = 0; j < 4; ++j)
      for (std::int64_t i = 0; i < 5; ++i) {
        const double want = e.slope * static_cast<double>(i + 5 * j + 20 * k) + e.inter;
        REQUIRE(v.samples[static_cast<std::size_t>(i + 5 * j + 20 * k)] == static_cast<float>(want));
      }
}

std::string slurp(const fs::path& p) { return test::read_text(p); }

}  // namespace

TEST_CASE("MetaImage, VTK ImageData and NIfTI files written by VTK and NiBabel read exactly", "[unit][formats]") {
  for (const auto& e : kFiles) check_grid(sweep::read_volume(kShipped / e.file), e);
}

TEST_CASE("files freshly written by this machine's VTK and NiBabel read exactly", "[unit][formats]") {
  if (std::system("/usr/bin/python3 -c 'import vtk, nibabel' >/dev/null 2>&1") != 0) {
    test::skip("python3-vtk9 or python3-nibabel not installed; the shipped files they wrote were read above");
    return;
  }
  test::ScratchDir dir("formats");
  REQUIRE(
      std::system(("/usr/bin/python3 '" + (kShipped / "make_formats.py").string() + "' '" + dir.path().string() + "'")
                      .c_str()) == 0);
  for (const auto& e : kFiles) check_grid(sweep::read_volume(dir / e.file), e);
}

TEST_CASE("convert writes NRRD that reads back to the same samples, type and spacing", "[unit][formats]") {
  test::ScratchDir dir("formats");
  for (const auto& e : kFiles) {
    const auto v = sweep::read_volume(kShipped / e.file);
    sweep::write_nrrd(v, dir / "out.nhdr");
    check_grid(sweep::read_volume(dir / "out.nhdr"), e);
    CHECK(fs::exists(dir / "out.raw"));
    sweep::write_nrrd(v, dir / "one.nrrd");
    check_grid(sweep::read_volume(dir / "one.nrrd"), e);
  }
  CHECK_THROWS_AS(sweep::write_nrrd(sweep::read_volume(kShipped / "mha_uint8.mha"), dir / "x.vtk"), parz::OutputError);
}

TEST_CASE("bad MetaImage, VTI and NIfTI files give an error naming the file and the fault", "[unit][formats]") {
  test::ScratchDir dir("formats");
  auto write = [&](const std::string& name, const std::string& text) {
    test::write_text(dir / name, text);
    return dir / name;
  };
  auto cut = [&](const char* shipped, std::size_t drop) {
    std::string s = slurp(kShipped / shipped);
    s.resize(s.size() - drop);
    return write(std::string("cut_") + shipped, s);
  };
  const std::string mha_header = "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n";
  CHECK_THROWS_WITH(sweep::read_volume(cut("mha_uint8.mha", 5)), Contains("truncated data"));
  CHECK_THROWS_WITH(sweep::read_volume(write("nodata.mhd", mha_header + "ElementDataFile = missing.raw\n")),
                    Contains("file not found"));
  CHECK_THROWS_WITH(sweep::read_volume(write(
                        "type.mha", "NDims = 3\nDimSize = 2 2 2\nElementType = MET_DOUBLE\nElementDataFile = LOCAL\n")),
                    Contains("MET_DOUBLE' is not supported"));
  CHECK_THROWS_WITH(sweep::read_volume(write(
                        "dims.mha", "NDims = 2\nDimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n")),
                    Contains("only 3-D"));
  CHECK_THROWS_WITH(sweep::read_volume(
                        write("rot.mha", mha_header + "TransformMatrix = 0 1 0 1 0 0 0 0 1\nElementDataFile = LOCAL\n" +
                                             std::string(8, 'x'))),
                    Contains("not the identity"));
  CHECK_THROWS_WITH(sweep::read_volume(write("huge.mha",
                                             "NDims = 3\nDimSize = 100000 100000 100000\nElementType = MET_UCHAR\n"
                                             "ElementDataFile = LOCAL\n")),
                    Contains("DimSize"));
  CHECK_THROWS_WITH(sweep::read_volume(write("nokey.mha", mha_header)), Contains("no ElementDataFile"));

  CHECK_THROWS_WITH(sweep::read_volume(write("bad.vti", "<VTKFile type=\"ImageData\"><ImageData")),
                    Contains("malformed XML"));
  CHECK_THROWS_WITH(sweep::read_volume(write("poly.vti", "<VTKFile type=\"PolyData\"/>")), Contains("only ImageData"));
  CHECK_THROWS_WITH(sweep::read_volume(cut("vti_appended_raw_z.vti", 60)), Contains("vti"));
  {
    std::string s = slurp(kShipped / "vti_binary.vti");
    s.replace(s.find("type=\"Int16\""), 12, "type=\"Int64\"");
    CHECK_THROWS_WITH(sweep::read_volume(write("int64.vti", s)), Contains("type 'Int64' is not supported"));
    s = slurp(kShipped / "vti_binary.vti");
    s.replace(s.find("WholeExtent=\"0 4"), 16, "WholeExtent=\"0 9");
    CHECK_THROWS_WITH(sweep::read_volume(write("extent.vti", s)), Contains("the extent needs"));
  }

  CHECK_THROWS_WITH(sweep::read_volume(cut("nifti1_uint8.nii", 20)), Contains("data truncated"));
  CHECK_THROWS_WITH(sweep::read_volume(write("text.nii", std::string(400, 'x'))), Contains("not a NIfTI file"));
  CHECK_THROWS_WITH(sweep::read_volume(write("short.nii", "abc")), Contains("too short"));
  {
    std::string s = slurp(kShipped / "nifti1_uint8.nii");
    s[70] = 64;  // datatype FLOAT64, bitpix 64
    s[71] = 0;
    s[72] = 64;
    CHECK_THROWS_WITH(sweep::read_volume(write("f64.nii", s)), Contains("is not supported"));
    // found by fuzz_nifti: libnifti indexes fixed arrays with dim[0] and overflowed its stack
    s = slurp(kShipped / "nifti2_float.nii");
    const std::int64_t ndim = 16777212;
    std::memcpy(s.data() + 16, &ndim, 8);
    CHECK_THROWS_WITH(sweep::read_volume(write("dim0.nii", s)), Contains("dim[0] is 16777212; NIfTI allows 1..7"));
    s = slurp(kShipped / "nifti1_uint8.nii");
    s[72] = 16;  // bitpix 16 for UINT8
    CHECK_THROWS_WITH(sweep::read_volume(write("bitpix.nii", s)), Contains("bitpix 16 does not match"));
  }
}
