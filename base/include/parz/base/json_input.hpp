// Reading JSON a user wrote: scene files, --set values, sweep specs, profiles, run.json.
// nlohmann's parser is iterative, but copying or destroying a value is recursive, and it
// keeps the last of duplicate keys without a word. parse_json is the one entry point:
// nesting is capped at parse time (kMaxJsonDepth), a duplicate key is refused with its path,
// a number outside double's range ("1e999") is an error, and every message names the source
// and is cut to a readable length (short_text) however long the offending text was.
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "parz/base/text.hpp"

namespace parz {

/// Deepest nesting accepted; a scene needs 4 levels, a sweep spec 6, a run.json 5.
constexpr int kMaxJsonDepth = 64;

/// Largest JSON input read (scenes, specs, profiles, run.json, results.jsonl): a run.json of
/// 1024 workers and a million tasks is about 200 MB.
constexpr std::uint64_t kMaxJsonBytes = std::uint64_t{512} << 20;

/// The bytes of a regular file of at most `max_bytes`. InputError "PATH: ..." for a missing
/// file, a directory, or anything that is not a regular file (a FIFO would block forever,
/// /dev/zero never ends), or one too large; `kind` names what was expected ("scene file").
/// A FIFO is opened without blocking, so the refusal is immediate.
std::string read_regular_file(const std::filesystem::path& path, const std::string& kind, std::uint64_t max_bytes);

/// Parse `text` strictly; InputError "`source`: ..." with the line, column or key path.
nlohmann::json parse_json(std::string_view text, const std::string& source);
/// Read and parse a JSON file (InputError for a directory, a missing file, bad JSON);
/// `kind` names it in messages ("cannot open scene file").
nlohmann::json read_json_file(const std::filesystem::path& path, const std::string& kind = "JSON file");

/// A JSON value as text, cut like short_text.
std::string short_dump(const nlohmann::json& v, std::size_t max = 80);
/// Serialise for a file: invalid UTF-8 in strings (a path with Latin-1 bytes) becomes U+FFFD
/// instead of throwing.
std::string dump_for_file(const nlohmann::json& v, int indent = 2);

}  // namespace parz
