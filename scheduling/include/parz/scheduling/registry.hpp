// Policies by name: a registry entry holds a one-line description, typed parameters with
// defaults and valid ranges, the determinism/granularity/locking notes of docs/policies.md,
// and a factory. Specs are "name" or "name:key=value,key=value". Unknown names, unknown
// parameters and out-of-range values are errors that list what is valid: a typo in a sweep
// script fails instead of silently running the default. A Registry is filled at start-up and
// then only read; reads are thread-safe.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "parz/base/error.hpp"
#include "parz/scheduling/policy.hpp"

namespace parz::sched {

/// Bad policy name, parameter or value; the message lists the valid choices.
class PolicyError : public UsageError {
 public:
  using UsageError::UsageError;
};

enum class ParamType { integer, real, boolean };

struct ParamSpec {
  std::string name;
  ParamType type = ParamType::integer;
  double default_value = 0;
  double min = 0, max = 0;  ///< inclusive valid range (booleans: 0..1)
  std::string help;
  std::string describe() const;  ///< "quantum_ms=2 (real, 0.01..10000): ..."
};

/// Parameter values resolved against their specs (every parameter present).
class ParamValues {
 public:
  double real(const std::string& key) const;
  long long integer(const std::string& key) const;
  bool boolean(const std::string& key) const;
  void set(const std::string& key, double v) { values_[key] = v; }
  std::string str() const;  ///< "a=1,b=2.5" in name order
  const std::map<std::string, double>& values() const { return values_; }

 private:
  std::map<std::string, double> values_;
};

/// What a policy does, typed, so that tools and tests select policies by it (docs/policies.md's
/// table is generated from these: `parzsweep policies --markdown`).
struct PolicyTraits {
  bool bands = false;          ///< renders tasks in row bands (run_task with a BandRule)
  bool splits = false;         ///< cuts tasks' rows at run time (split or share events)
  bool deterministic = false;  ///< the tile-to-worker assignment follows from the input alone
  bool keeps_state = false;    ///< carries what it learnt from one frame to the next
  bool spawns = false;         ///< hands work to the framework's spawn pool (FrameContext::spawn)
  /// Parameter sets ("key=value,...") under which it cuts or hands out work as often as it
  /// can: the contract tests run each beside the defaults (Registry::contract_specs).
  std::vector<std::string> stress;
};

struct PolicyInfo {
  std::string name;
  std::string description;  ///< one line
  std::vector<ParamSpec> params;
  std::string granularity;  ///< smallest unit it schedules / splits to
  std::string determinism;  ///< whether tile-to-worker assignment is deterministic
  std::string locking;      ///< thread-safety and locking contract
  std::string origin;
  std::function<std::unique_ptr<Policy>(const ParamValues&)> make;
  PolicyTraits traits;
};

/// Resolve "key=value,key=value" (the grammar of every spec: policies, rank strategies)
/// against `params`, defaults for the rest; errors begin "KIND 'NAME': " and list what is valid.
ParamValues parse_param_values(std::string_view kind, const std::string& name, const std::vector<ParamSpec>& params,
                               std::string_view text);

class Registry {
 public:
  /// Add an entry; throws PolicyError on a duplicate name or a default outside its range.
  void add(PolicyInfo info);
  const std::vector<PolicyInfo>& all() const { return entries_; }
  std::vector<std::string> names() const;
  /// Throws PolicyError listing the valid names.
  const PolicyInfo& find(std::string_view name) const;
  /// Resolve "key=value,key=value" against `info`'s parameters (defaults for the rest).
  ParamValues parse_params(const PolicyInfo& info, std::string_view text) const;
  /// Resolve "name" or "name:key=value,..." (strict: "name:" is refused): the entry and every
  /// parameter's value, defaults included. Throws PolicyError.
  std::pair<const PolicyInfo*, ParamValues> parse_spec(std::string_view spec) const;
  /// Create from "name" or "name:key=value,...".
  std::unique_ptr<Policy> create(std::string_view spec) const;
  /// Every policy with its description, parameters and defaults (the `policies` command).
  std::string help() const;
  /// The policies as a Markdown table: traits, granularity, parameters (`policies --markdown`,
  /// docs/policies.md).
  std::string markdown() const;
  /// Every policy by name, then each with each of its stress parameter sets: the specs the
  /// contract tests run.
  std::vector<std::string> contract_specs() const;

  std::string default_policy;

 private:
  std::vector<PolicyInfo> entries_;
};

}  // namespace parz::sched
