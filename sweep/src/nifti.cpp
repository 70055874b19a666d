// NIfTI-1 and NIfTI-2 (.nii, .nii.gz; .hdr/.img pairs too) through Debian's libnifti2, the
// reference implementation. We check the header's size field and magic ourselves first
// (libnifti only prints to stderr and returns NULL), read the header alone, apply our sample
// limit and memory estimate, and only then let libnifti load the data.
#include <sys/mman.h>
#include <unistd.h>
#include <zlib.h>

#include <cstdio>
#include <mutex>
#include <vector>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "io_util.hpp"
#include "parz/base/json_input.hpp"
#include "parz/sweep/volume_io.hpp"

extern "C" {
#include <nifti2_io.h>
}

namespace parz::sweep {
namespace fs = std::filesystem;
using namespace io;

namespace {

struct NiftiFree {
  void operator()(nifti_image* n) const { nifti_image_free(n); }
};

// The first bytes of the header (through gzip when compressed): its size field says which
// version it is, in which byte order; the magic confirms it.
void check_header(const std::string& what, const fs::path& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) fail(what, "cannot open file");
  unsigned char h[548] = {};
  const int got = gzread(f, h, sizeof h);
  gzclose(f);
  if (got < 4) fail(what, "too short for a NIfTI header (" + std::to_string(std::max(got, 0)) + " bytes)");
  std::int32_t sz = 0;
  std::memcpy(&sz, h, 4);
  const std::int32_t swapped = static_cast<std::int32_t>(__builtin_bswap32(static_cast<std::uint32_t>(sz)));
  const bool v1 = sz == 348 || swapped == 348, v2 = sz == 540 || swapped == 540;
  if (!v1 && !v2)
    fail(what, "not a NIfTI file: the header size field is " + std::to_string(sz) + " (NIfTI-1 has 348, NIfTI-2 540)");
  if (got < (v1 ? 348 : 540)) fail(what, "truncated NIfTI header: " + std::to_string(got) + " bytes");
  const char* magic = reinterpret_cast<const char*>(v1 ? h + 344 : h + 4);
  const bool ok = v1 ? (std::memcmp(magic, "n+1", 4) == 0 || std::memcmp(magic, "ni1", 4) == 0)
                     : (std::memcmp(magic, "n+2", 3) == 0 || std::memcmp(magic, "ni2", 3) == 0);
  if (!ok) fail(what, "not a NIfTI file: bad magic (expected n+1/ni1 or n+2/ni2)");
  // libnifti trusts dim[0] and indexes fixed arrays with it (a fuzzed header with dim[0] =
  // 16777212 overflows its stack), so the fields it loops over are checked here first.
  const bool swap = sz != (v1 ? 348 : 540);
  auto i16 = [&](int off) {
    std::uint16_t u;
    std::memcpy(&u, h + off, 2);
    return static_cast<std::int16_t>(swap ? __builtin_bswap16(u) : u);
  };
  auto i64 = [&](int off) {
    std::uint64_t u;
    std::memcpy(&u, h + off, 8);
    return static_cast<std::int64_t>(swap ? __builtin_bswap64(u) : u);
  };
  const int dim_off = v1 ? 40 : 16, type_off = v1 ? 70 : 12, bitpix_off = v1 ? 72 : 14;
  const std::int64_t ndim = v1 ? i16(dim_off) : i64(dim_off);
  if (ndim < 1 || ndim > 7) fail(what, "dim[0] is " + std::to_string(ndim) + "; NIfTI allows 1..7 dimensions");
  for (int d = 1; d <= ndim; ++d) {
    const std::int64_t n = v1 ? i16(dim_off + 2 * d) : i64(dim_off + 8 * d);
    if (n < 1)
      fail(what, "dim[" + std::to_string(d) + "] is " + std::to_string(n) + "; every used dimension must be >= 1");
  }
  const int datatype = i16(type_off), bitpix = i16(bitpix_off);
  const int want_bits = datatype == DT_UINT8                            ? 8
                        : datatype == DT_UINT16 || datatype == DT_INT16 ? 16
                        : datatype == DT_FLOAT32                        ? 32
                                                                        : 0;
  if (want_bits == 0) {
    const char* name = nifti_datatype_is_valid(datatype, 1) ? nifti_datatype_string(datatype) : nullptr;
    fail(what, "datatype " + (name ? std::string(name) : std::to_string(datatype)) +
                   " is not supported (valid: UINT8, UINT16, INT16, FLOAT32)");
  }
  if (bitpix != want_bits)
    fail(what, "bitpix " + std::to_string(bitpix) + " does not match datatype " + nifti_datatype_string(datatype) +
                   " (" + std::to_string(want_bits) + " bits)");
}

/// The data file holds exactly `offset + bytes` (inflated when gzip'd): trailing bytes are
/// refused as in every other reader (libnifti reads what it needs and ignores the rest).
void check_data_length(const std::string& what, const char* data_file, std::int64_t offset, std::uint64_t bytes) {
  if (!data_file || offset < 0) return;
  const std::uint64_t expected = static_cast<std::uint64_t>(offset) + bytes;
  const std::string name = data_file;
  std::uint64_t found = 0;
  if (name.size() > 3 && name.compare(name.size() - 3, 3, ".gz") == 0) {
    gzFile f = gzopen(data_file, "rb");
    if (!f) fail(what, "cannot open data file '" + short_text(name) + "'");
    std::vector<char> buf(std::size_t{1} << 20);
    for (int n; (n = gzread(f, buf.data(), static_cast<unsigned>(buf.size()))) > 0;)
      found += static_cast<std::uint64_t>(n);
    gzclose(f);
  } else {
    found = file_size_or_fail(what, data_file);
  }
  if (found > expected)
    fail(what, "trailing bytes: the header's vox_offset " + std::to_string(offset) + " and " + std::to_string(bytes) +
                   " bytes of samples end at byte " + std::to_string(expected) + ", the data has " +
                   std::to_string(found) + " (" + std::to_string(found - expected) + " extra)");
}

/// libnifti writes some messages to stderr whatever its debug level: while it runs, stderr
/// goes to a memory file, and what it said is returned (to quote in our error, if any).
/// One call at a time (the redirect is process-wide).
template <typename F>
std::string quietly(F&& call) {
  static std::mutex mu;
  std::lock_guard lock(mu);
  std::fflush(stderr);
  const int saved = ::dup(2);
  const int mem = ::memfd_create("libnifti-stderr", MFD_CLOEXEC);
  if (saved < 0 || mem < 0) {
    if (saved >= 0) ::close(saved);
    if (mem >= 0) ::close(mem);
    call();
    return {};
  }
  ::dup2(mem, 2);
  struct Restore {
    int saved, mem;
    ~Restore() {
      std::fflush(stderr);
      ::dup2(saved, 2);
      ::close(saved);
    }
  } restore{saved, mem};
  call();
  std::fflush(stderr);
  std::string text(4096, '\0');
  const ssize_t n = ::pread(mem, text.data(), text.size(), 0);
  ::close(mem);
  text.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

}  // namespace

Volume read_nifti(const fs::path& path, const LoadOptions& options) {
  const std::string what = path.string();
  file_size_or_fail(what, path);
  check_header(what, path);
  nifti_set_debug_level(0);  // its messages go to stderr; ours are thrown
  std::unique_ptr<nifti_image, NiftiFree> nim;
  const std::string said = quietly([&] { nim.reset(nifti_image_read(path.c_str(), 0)); });
  if (!nim)
    fail(what, "libnifti could not read the header (inconsistent dimensions or a missing .img)" +
                   (said.empty() ? std::string() : ": " + short_text(said, 200)));
  if (nim->ndim > 3 && (nim->nt > 1 || nim->nu > 1 || nim->nv > 1 || nim->nw > 1))
    fail(what, "dim: " + std::to_string(nim->ndim) + "-D image with " + std::to_string(nim->nt) +
                   " time points; only 3-D scalar volumes are supported");
  VoxelType type{};
  switch (nim->datatype) {
    case DT_UINT8: type = VoxelType::uint8; break;
    case DT_UINT16: type = VoxelType::uint16; break;
    case DT_INT16: type = VoxelType::int16; break;
    case DT_FLOAT32: type = VoxelType::float32; break;
    default:
      fail(what, std::string("datatype ") + nifti_datatype_string(nim->datatype) +
                     " is not supported (valid: UINT8, UINT16, INT16, FLOAT32)");
  }
  const std::array<std::int64_t, 3> dims{nim->nx, nim->ny, std::max<std::int64_t>(nim->nz, 1)};
  std::array<double, 3> spacing{std::abs(nim->dx), std::abs(nim->dy), std::abs(nim->dz)};
  for (int a = 0; a < 3; ++a)
    if (spacing[a] == 0) spacing[a] = 1;  // pixdim 0: "unknown", as ITK and nibabel read it
  const std::int64_t n = checked_sample_count(what + ": dim", dims, options, voxel_bytes(type));
  if (nim->nvox != n)
    fail(what, "dim: libnifti counts " + std::to_string(nim->nvox) + " voxels, the grid " + std::to_string(n));
  int loaded = -1;
  const std::string load_said = quietly([&] { loaded = nifti_image_load(nim.get()); });
  if (loaded != 0 || !nim->data)
    fail(what, "data truncated or unreadable (expected " +
                   std::to_string(n * static_cast<std::int64_t>(voxel_bytes(type))) + " bytes)" +
                   (load_said.empty() ? std::string() : ": libnifti: " + short_text(load_said, 200)));
  // libnifti has swapped the data to this host's (little-endian) order
  Volume v = decode_samples(what, static_cast<const unsigned char*>(nim->data),
                            static_cast<std::size_t>(nim->nvox) * static_cast<std::size_t>(nim->nbyper), dims, type,
                            Endian::little, spacing, options);
  check_data_length(what, nim->iname, nim->iname_offset,
                    static_cast<std::uint64_t>(nim->nvox) * static_cast<std::uint64_t>(nim->nbyper));
  const double slope = nim->scl_slope, inter = nim->scl_inter;
  if (std::isfinite(slope) && slope != 0 && (slope != 1 || inter != 0)) {  // NIfTI: slope 0 means unscaled
    if (!std::isfinite(inter)) fail(what, "scl_inter is " + gfmt(inter) + "; it must be finite");
    for (float& s : v.samples) s = static_cast<float>(slope * s + inter);
    v.type = VoxelType::float32;
    v.update_statistics();
    // the scaled values are checked as the stored ones were: a slope of 3e38 makes Inf of them
    if (v.non_finite_count > 0 && options.non_finite == NonFinitePolicy::reject)
      fail(what, "scl_slope " + gfmt(slope) + " and scl_inter " + gfmt(inter) + " make " +
                     std::to_string(v.non_finite_count) + " samples non-finite (first at index " +
                     std::to_string(v.first_non_finite) +
                     "): float32 holds at most 3.4e38; reject is the default, "
                     "choose transparent to render them as empty");
  }
  return v;
}

}  // namespace parz::sweep
