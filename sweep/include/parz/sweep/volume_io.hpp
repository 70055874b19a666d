// Readers for volumes on disk: headerless raw (`name_XxYxZ_type.raw`, or explicit layout)
// and NRRD (attached or detached header, raw or gzip encoding, either endian).
// All readers are reentrant (no global state) and throw InputError naming the file and what is
// wrong; they never read past a buffer and never allocate more than LoadOptions::max_bytes.
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>

#include "parz/sweep/volume.hpp"

namespace parz::sweep {

enum class Endian { little, big };

struct LoadOptions {
  NonFinitePolicy non_finite = NonFinitePolicy::reject;
  /// Upper bound on the in-memory sample storage (bytes of float). Default 8 GiB.
  std::uint64_t max_bytes = std::uint64_t{8} << 30;
};

/// Explicit layout for a headerless raw file; fields left empty come from the file name.
struct RawLayout {
  std::optional<std::array<std::int64_t, 3>> dims;
  std::optional<VoxelType> type;
  Endian endian = Endian::little;
  std::array<double, 3> spacing{1.0, 1.0, 1.0};
  std::uint64_t byte_offset = 0;  ///< bytes before the samples (a header to skip)
};

/// Parse a voxel type name: uint8/uchar, uint16/ushort, int16/short, float32/float (NRRD spellings too).
std::optional<VoxelType> parse_voxel_type(std::string_view name);

Volume read_raw(const std::filesystem::path& path, const RawLayout& layout = {}, const LoadOptions& options = {});
Volume read_nrrd(const std::filesystem::path& path, const LoadOptions& options = {});
/// MetaImage: .mhd (header, data in ElementDataFile) or .mha (data attached); scalar 3-D,
/// MET_UCHAR/USHORT/SHORT/FLOAT, raw or zlib-compressed, identity TransformMatrix.
Volume read_metaimage(const std::filesystem::path& path, const LoadOptions& options = {});
/// VTK XML ImageData (.vti): one piece, scalar point data (UInt8/UInt16/Int16/Float32) as
/// ascii, base64 binary or appended (raw or base64), optionally zlib-compressed.
Volume read_vti(const std::filesystem::path& path, const LoadOptions& options = {});
/// NIfTI-1/2 (.nii, .nii.gz, .hdr/.img) through libnifti2: 3-D scalar UINT8/UINT16/INT16/
/// FLOAT32; scl_slope/scl_inter applied (then float32); orientation matrices not applied
/// (the grid is rendered in index order with pixdim spacings).
Volume read_nifti(const std::filesystem::path& path, const LoadOptions& options = {});
/// Dispatch on the extension: .nrrd/.nhdr NRRD, .mhd/.mha MetaImage, .vti VTK ImageData,
/// .nii/.nii.gz/.hdr NIfTI, anything else raw by name.
Volume read_volume(const std::filesystem::path& path, const LoadOptions& options = {});
/// Write NRRD: .nhdr (header, with a .raw beside it) or .nrrd (attached); the volume's own
/// type, little-endian, its spacings. Nothing half-written (OutputError naming the path).
void write_nrrd(const Volume& volume, const std::filesystem::path& path);

/// Decode a sample buffer (file bytes) into a volume, with the same checks as the readers.
/// `what` names the source in error messages.
Volume decode_samples(const std::string& what, const unsigned char* data, std::size_t size,
                      std::array<std::int64_t, 3> dims, VoxelType type, Endian endian, std::array<double, 3> spacing,
                      const LoadOptions& options);

/// Checked nx*ny*nz and its float storage against options.max_bytes and the memory this
/// process can allocate (with `file_voxel_bytes` per sample of file data held beside it);
/// throws InputError.
std::int64_t checked_sample_count(const std::string& what, std::array<std::int64_t, 3> dims, const LoadOptions& options,
                                  std::size_t file_voxel_bytes = 0);

}  // namespace parz::sweep
