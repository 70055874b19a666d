// Volume readers: every real dataset through both of its names, and every bad-input case
// with the content of its error message.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "parz/base/error.hpp"
#include "parz/sweep/volume_io.hpp"
#include "support/support.hpp"

using namespace parz::sweep;
using Catch::Matchers::Contains;
using parz::test::ScratchDir;
using parz::test::write_bytes;
using parz::test::write_text;

namespace {

/// Independent min/max straight from the little-endian file bytes.
std::pair<double, double> scan_range(const std::vector<unsigned char>& b, VoxelType t) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  const std::size_t vb = voxel_bytes(t);
  for (std::size_t i = 0; i + vb <= b.size(); i += vb) {
    double v = 0;
    if (t == VoxelType::uint8) v = b[i];
    if (t == VoxelType::uint16) v = static_cast<std::uint16_t>(b[i] | (b[i + 1] << 8));
    if (t == VoxelType::int16) v = static_cast<std::int16_t>(static_cast<std::uint16_t>(b[i] | (b[i + 1] << 8)));
    if (t == VoxelType::float32) {
      float f;
      std::memcpy(&f, &b[i], 4);
      v = f;
    }
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  return {lo, hi};
}

std::vector<unsigned char> slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST_CASE("every dataset in shared/data reads through its header and its raw name", "[data][io]") {
  const auto dir = parz::test::data_dir();
  if (!dir) {
    parz::test::skip(std::string("no dataset directory at ") + PARZ_DEFAULT_DATA_DIR + " (set PARZ_DATA_DIR)");
    return;
  }
  std::ifstream jf(*dir / "datasets.json");
  REQUIRE(jf);
  const auto meta = nlohmann::json::parse(jf);
  REQUIRE(meta["datasets"].size() > 0);
  for (const auto& d : meta["datasets"]) {
    const std::string name = d["name"];
    INFO("dataset " << name);
    const auto type = parse_voxel_type(d["type"].get<std::string>());
    REQUIRE(type);
    const std::array<std::int64_t, 3> dims = {d["dims"][0], d["dims"][1], d["dims"][2]};
    const std::array<double, 3> spacing = {d["spacing"][0], d["spacing"][1], d["spacing"][2]};
    const auto bytes = slurp(*dir / d["file"].get<std::string>());
    const auto [lo, hi] = scan_range(bytes, *type);

    const Volume h = read_volume(*dir / d["header"].get<std::string>());
    RawLayout layout;
    layout.spacing = spacing;
    const Volume r = read_raw(*dir / d["file"].get<std::string>(), layout);
    for (const Volume* v : {&h, &r}) {
      CHECK(v->dims == dims);
      CHECK(v->type == *type);
      CHECK(v->spacing == spacing);
      CHECK(v->value_min == lo);
      CHECK(v->value_max == hi);
      CHECK(v->non_finite_count == 0);
      const auto back = to_bytes(*v);
      CHECK(parz::test::sha256_hex(back.data(), back.size()) == d["sha256"].get<std::string>());
    }
  }
}

TEST_CASE("raw files: name parsing, explicit layout and endianness", "[unit][io]") {
  ScratchDir dir("raw");
  std::vector<unsigned char> b;
  for (int i = 0; i < 2 * 3 * 4; ++i) {
    b.push_back(static_cast<unsigned char>(i));
    b.push_back(1);
  }
  write_bytes(dir / "t_2x3x4_uint16.raw", b);
  const Volume v = read_raw(dir / "t_2x3x4_uint16.raw");
  CHECK(v.dims == std::array<std::int64_t, 3>{2, 3, 4});
  CHECK(v.at(1, 0, 0) == 256 + 1);
  CHECK(v.at(1, 2, 3) == 256 + 23);

  RawLayout big;
  big.dims = std::array<std::int64_t, 3>{2, 3, 4};
  big.type = VoxelType::uint16;
  big.endian = Endian::big;
  big.spacing = {1, 2, 3};
  write_bytes(dir / "nameless.bin", b);
  const Volume w = read_raw(dir / "nameless.bin", big);
  CHECK(w.at(1, 0, 0) == 256 * 1 + 1);
  CHECK(w.at(0, 0, 0) == 1);  // bytes 00 01 read big-endian
  CHECK(w.spacing == std::array<double, 3>{1, 2, 3});
  CHECK_THROWS_WITH(read_raw(dir / "nameless.bin"), Contains("name_XxYxZ_type.raw"));
}

TEST_CASE("NRRD: attached header, gzip, big endian, byte skip, space directions", "[unit][io]") {
  ScratchDir dir("nrrd");
  std::vector<unsigned char> le, be;
  for (int i = 0; i < 8; ++i) {
    const auto s = static_cast<std::int16_t>(-100 * i);
    const auto u = static_cast<std::uint16_t>(s);
    le.push_back(u & 0xff);
    le.push_back(u >> 8);
    be.push_back(u >> 8);
    be.push_back(u & 0xff);
  }
  const std::string head = "NRRD0004\n# a comment\ntype: short\ndimension: 3\nsizes: 2 2 2\n";

  write_text(dir / "a.nrrd",
             head + "spacings: 1 1 2\nencoding: raw\nendian: big\nkey:=value\n\n" + std::string(be.begin(), be.end()));
  const Volume a = read_nrrd(dir / "a.nrrd");
  CHECK(a.type == VoxelType::int16);
  CHECK(a.at(1, 1, 1) == -700);
  CHECK(a.value_min == -700);
  CHECK(a.spacing == std::array<double, 3>{1, 1, 2});

  const auto gz = parz::test::gzip(le);
  write_bytes(dir / "g.raw.gz", gz);
  write_text(dir / "g.nhdr", head +
                                 "encoding: gzip\nendian: little\ndata file: g.raw.gz\n"
                                 "space directions: (0.5,0,0) (0,0.5,0) (0,0,1.5)\n");
  const Volume g = read_nrrd(dir / "g.nhdr");
  CHECK(g.at(0, 1, 0) == -200);
  CHECK(g.spacing == std::array<double, 3>{0.5, 0.5, 1.5});

  std::vector<unsigned char> skipped(5 + le.size(), 0xEE);  // 5 junk bytes, then the samples
  for (std::size_t i = 0; i < le.size(); ++i) skipped[5 + i] = le[i];
  write_bytes(dir / "s.raw", skipped);
  write_text(dir / "s.nhdr", head + "encoding: raw\nendian: little\nbyte skip: 5\ndata file: s.raw\n");
  CHECK(read_nrrd(dir / "s.nhdr").at(1, 0, 1) == -500);
  write_text(dir / "e.nhdr", head + "encoding: raw\nendian: little\nbyte skip: -1\ndata file: s.raw\n");
  CHECK(read_nrrd(dir / "e.nhdr").at(1, 0, 1) == -500);
}

TEST_CASE("bad volume input gives a clear error naming the file and the fault", "[unit][io][errors]") {
  ScratchDir dir("bad");
  const auto p = [&](const std::string& n) { return dir / n; };
  std::vector<unsigned char> b64(64, 7);

  SECTION("missing file") {
    CHECK_THROWS_WITH(read_volume(p("none_4x4x4_uint8.raw")),
                      Contains("none_4x4x4_uint8.raw") && Contains("file not found"));
    CHECK_THROWS_WITH(read_volume(p("none.nhdr")), Contains("file not found"));
  }
  SECTION("truncated and trailing raw data") {
    write_bytes(p("t_4x4x4_uint8.raw"), std::vector<unsigned char>(10, 0));
    CHECK_THROWS_WITH(read_volume(p("t_4x4x4_uint8.raw")),
                      Contains("t_4x4x4_uint8.raw") && Contains("truncated data: expected 64 bytes, found 10"));
    write_bytes(p("l_4x4x4_uint8.raw"), std::vector<unsigned char>(70, 0));
    CHECK_THROWS_WITH(read_volume(p("l_4x4x4_uint8.raw")), Contains("trailing bytes: expected 64 bytes, found 70"));
  }
  SECTION("zero, negative, overflowing and oversized dims") {
    write_bytes(p("z_0x4x4_uint8.raw"), {});
    CHECK_THROWS_WITH(read_volume(p("z_0x4x4_uint8.raw")), Contains("dimension 0 is 0"));
    write_text(p("n.nhdr"), "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 -4 4\nencoding: raw\ndata file: x.raw\n");
    CHECK_THROWS_WITH(read_volume(p("n.nhdr")), Contains("n.nhdr") && Contains("dimension 1 is -4"));
    write_bytes(p("o_4294967296x4294967296x2_uint8.raw"), {});
    CHECK_THROWS_WITH(read_volume(p("o_4294967296x4294967296x2_uint8.raw")), Contains("overflow"));
    write_bytes(p("m_100x100x100_uint8.raw"), {});
    LoadOptions small;
    small.max_bytes = 1000;
    CHECK_THROWS_WITH(read_volume(p("m_100x100x100_uint8.raw"), small),
                      Contains("need 4000000 bytes") && Contains("memory limit of 1000 bytes"));
    write_bytes(p("h_99999999999999999999x1x1_uint8.raw"), {});
    CHECK_THROWS_WITH(read_volume(p("h_99999999999999999999x1x1_uint8.raw")), Contains("too large"));
  }
  SECTION("unknown type and encoding") {
    write_bytes(p("u_4x4x4_float64.raw"), b64);
    CHECK_THROWS_WITH(read_volume(p("u_4x4x4_float64.raw")), Contains("unknown voxel type 'float64'"));
    write_text(p("ut.nhdr"),
               "NRRD0004\ntype: int\ndimension: 3\nsizes: 4 4 4\nencoding: raw\nendian: little\ndata file: x.raw\n");
    CHECK_THROWS_WITH(read_volume(p("ut.nhdr")),
                      Contains("line 2: type") && Contains("unknown or unsupported type 'int'"));
    write_text(p("ue.nhdr"), "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: hex\ndata file: x.raw\n");
    CHECK_THROWS_WITH(read_volume(p("ue.nhdr")), Contains("unsupported encoding 'hex'"));
  }
  SECTION("malformed headers") {
    write_text(p("mh.nhdr"), "NRRD0004\ntype: uint8\nsizes 4 4 4\n");
    CHECK_THROWS_WITH(read_volume(p("mh.nhdr")),
                      Contains("mh.nhdr") && Contains("line 3: malformed header line 'sizes 4 4 4'"));
    write_text(p("magic.nhdr"), "P6\n4 4\n");
    CHECK_THROWS_WITH(read_volume(p("magic.nhdr")), Contains("not a NRRD file"));
    write_text(p("uf.nhdr"), "NRRD0004\ntype: uint8\ncolour: red\n");
    CHECK_THROWS_WITH(read_volume(p("uf.nhdr")), Contains("line 3: unknown NRRD field 'colour'"));
    write_text(p("d4.nhdr"), "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 1 4 4 4\nencoding: raw\ndata file: x.raw\n");
    CHECK_THROWS_WITH(read_volume(p("d4.nhdr")), Contains("only 3-D"));
    write_text(p("sd.nhdr"),
               "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n"
               "space directions: (0.7,0.7,0) (0,1,0) (0,0,1)\ndata file: x.raw\n");
    CHECK_THROWS_WITH(read_volume(p("sd.nhdr")), Contains("not axis-aligned"));
    write_text(p("ne.nhdr"), "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 4 4 4\nencoding: raw\ndata file: x.raw\n");
    CHECK_THROWS_WITH(read_volume(p("ne.nhdr")), Contains("missing field 'endian'"));
    write_text(p("sp.nhdr"),
               "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nspacings: 1 0 1\nencoding: raw\ndata file: x.raw\n");
    CHECK_THROWS_WITH(read_volume(p("sp.nhdr")), Contains("must lie in"));
  }
  SECTION("detached data problems") {
    write_text(p("md.nhdr"),
               "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\ndata file: absent.raw\n");
    CHECK_THROWS_WITH(read_volume(p("md.nhdr")), Contains("absent.raw") && Contains("file not found"));
    write_bytes(p("short.raw"), std::vector<unsigned char>(63, 0));
    write_text(p("tr.nhdr"),
               "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\ndata file: short.raw\n");
    CHECK_THROWS_WITH(read_volume(p("tr.nhdr")),
                      Contains("short.raw") && Contains("truncated data: expected 64 bytes, found 63"));
    auto gz = parz::test::gzip(b64);
    gz.resize(gz.size() / 2);
    write_bytes(p("cut.gz"), gz);
    write_text(p("gt.nhdr"), "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\ndata file: cut.gz\n");
    CHECK_THROWS_WITH(read_volume(p("gt.nhdr")), Contains("truncated data"));
    write_bytes(p("long.gz"), parz::test::gzip(std::vector<unsigned char>(65, 0)));
    write_text(p("gl.nhdr"), "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\ndata file: long.gz\n");
    CHECK_THROWS_WITH(read_volume(p("gl.nhdr")), Contains("trailing bytes"));
    write_bytes(p("junk.gz"), std::vector<unsigned char>(40, 0x55));
    write_text(p("gj.nhdr"), "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\ndata file: junk.gz\n");
    CHECK_THROWS_WITH(read_volume(p("gj.nhdr")), Contains("gzip"));
    write_text(p("att.nrrd"), "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n\nshort");
    CHECK_THROWS_WITH(read_volume(p("att.nrrd")),
                      Contains("att.nrrd") && Contains("truncated data: expected 64 bytes, found 5"));
  }
  SECTION("NaN and Inf in float data: rejected by default, counted when transparent") {
    std::vector<float> f(2 * 2 * 2, 1.5f);
    f[5] = std::numeric_limits<float>::quiet_NaN();
    f[6] = std::numeric_limits<float>::infinity();
    std::vector<unsigned char> bytes(f.size() * 4);
    std::memcpy(bytes.data(), f.data(), bytes.size());
    write_bytes(p("nan_2x2x2_float32.raw"), bytes);
    CHECK_THROWS_WITH(read_volume(p("nan_2x2x2_float32.raw")),
                      Contains("nan_2x2x2_float32.raw") && Contains("2 non-finite samples") &&
                          Contains("first at index 5") && Contains("i,j,k = 1,0,1"));
    LoadOptions t;
    t.non_finite = NonFinitePolicy::transparent;
    const Volume v = read_volume(p("nan_2x2x2_float32.raw"), t);
    CHECK(v.non_finite_count == 2);
    CHECK(v.first_non_finite == 5);
    CHECK(v.value_min == 1.5);
    CHECK(v.value_max == 1.5);
  }
}
