#include "parz/scheduling/registry.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "parz/base/text.hpp"

namespace parz::sched {
namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::string fmt(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

std::string type_name(ParamType t) {
  switch (t) {
    case ParamType::integer: return "integer";
    case ParamType::real: return "real";
    case ParamType::boolean: return "boolean";
  }
  return "?";
}

// A decimal number as people write it: [-+]digits[.digits][e[-+]digits]. strtod alone would
// also take hex ("0x10"), "inf", "nan" and leading blanks.
bool is_decimal(std::string_view v) {
  std::size_t i = 0;
  auto digits = [&] {
    const std::size_t b = i;
    while (i < v.size() && v[i] >= '0' && v[i] <= '9') ++i;
    return i - b;
  };
  if (i < v.size() && (v[i] == '-' || v[i] == '+')) ++i;
  std::size_t n = digits();
  if (i < v.size() && v[i] == '.') {
    ++i;
    n += digits();
  }
  if (n == 0) return false;
  if (i < v.size() && (v[i] == 'e' || v[i] == 'E')) {
    ++i;
    if (i < v.size() && (v[i] == '-' || v[i] == '+')) ++i;
    if (digits() == 0) return false;
  }
  return i == v.size();
}

std::string cut(std::string_view s) { return short_text(s, 60); }

}  // namespace

std::string ParamSpec::describe() const {
  // an integer's range as integers ("1..1048576", not "1..1.04858e+06")
  auto bound = [&](double v) { return type == ParamType::integer ? std::to_string(std::llround(v)) : fmt(v); };
  return name + "=" + bound(default_value) + " (" + type_name(type) + ", " + bound(min) + ".." + bound(max) +
         "): " + help;
}

double ParamValues::real(const std::string& key) const {
  const auto it = values_.find(key);
  if (it == values_.end()) throw PolicyError("no parameter '" + key + "'");
  return it->second;
}
long long ParamValues::integer(const std::string& key) const { return std::llround(real(key)); }
bool ParamValues::boolean(const std::string& key) const { return real(key) != 0; }
std::string ParamValues::str() const {
  std::string s;
  for (const auto& [k, v] : values_) s += (s.empty() ? "" : ",") + k + "=" + fmt(v);
  return s;
}

void Registry::add(PolicyInfo info) {
  for (const auto& e : entries_)
    if (e.name == info.name) throw PolicyError("policy '" + info.name + "' registered twice");
  for (const auto& p : info.params)
    if (!(p.default_value >= p.min && p.default_value <= p.max))
      throw PolicyError("policy '" + info.name + "': default of '" + p.name + "' outside its range");
  if (!info.make) throw PolicyError("policy '" + info.name + "' has no factory");
  for (const auto& s : info.traits.stress)  // a stress set must itself be a valid spec
    (void)parse_param_values("policy", info.name, info.params, s);
  entries_.push_back(std::move(info));
}

std::vector<std::string> Registry::names() const {
  std::vector<std::string> n;
  for (const auto& e : entries_) n.push_back(e.name);
  return n;
}

const PolicyInfo& Registry::find(std::string_view name) const {
  for (const auto& e : entries_)
    if (e.name == name) return e;
  throw PolicyError("unknown policy '" + cut(name) + "' (valid: " + join(names()) + ")");
}

ParamValues parse_param_values(std::string_view kind, const std::string& name, const std::vector<ParamSpec>& params,
                               std::string_view text) {
  const std::string who = std::string(kind) + " '" + name + "'";
  ParamValues out;
  for (const auto& p : params) out.set(p.name, p.default_value);
  std::vector<std::string> valid;
  for (const auto& p : params) valid.push_back(p.name);
  const std::string valid_list = valid.empty() ? "it takes no parameters" : "valid: " + join(valid);
  std::vector<std::string> seen;
  // The grammar (the same everywhere a policy spec is read): NAME[:key=value(,key=value)*];
  // no empty item, no trailing comma, decimal numbers only.
  std::size_t pos = 0;
  while (pos < text.size()) {
    auto comma = text.find(',', pos);
    if (comma == std::string_view::npos) comma = text.size();
    const std::string item(text.substr(pos, comma - pos));
    if (item.empty() || comma + 1 == text.size())
      throw PolicyError(who + ": empty parameter in '" + cut(text) + "' (a stray or trailing comma)");
    pos = comma + 1;
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw PolicyError(who + ": parameter '" + cut(item) + "' is not key=value (" + valid_list + ")");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    const ParamSpec* spec = nullptr;
    for (const auto& p : params)
      if (p.name == key) spec = &p;
    if (!spec) throw PolicyError(who + ": unknown parameter '" + cut(key) + "' (" + valid_list + ")");
    for (const auto& s : seen)
      if (s == key) throw PolicyError(who + ": parameter '" + key + "' given twice");
    seen.push_back(key);
    double v = 0;
    if (spec->type == ParamType::boolean) {
      if (value == "true" || value == "1") v = 1;
      else if (value == "false" || value == "0") v = 0;
      else throw PolicyError(who + ": " + key + "='" + cut(value) + "' is not a boolean (true/false)");
    } else {
      v = is_decimal(value) ? std::strtod(value.c_str(), nullptr) : std::nan("");
      if (!std::isfinite(v))
        throw PolicyError(who + ": " + key + "='" + cut(value) + "' is not a decimal number (e.g. 4, 0.5, 1e-3)");
      if (spec->type == ParamType::integer && v != std::floor(v))
        throw PolicyError(who + ": " + key + "='" + cut(value) + "' must be an integer");
      if (v < spec->min || v > spec->max)
        throw PolicyError(who + ": " + key + "=" + cut(value) + " is out of range " + fmt(spec->min) + ".." +
                          fmt(spec->max));
    }
    out.set(key, v);
  }
  return out;
}

ParamValues Registry::parse_params(const PolicyInfo& info, std::string_view text) const {
  return parse_param_values("policy", info.name, info.params, text);
}

std::pair<const PolicyInfo*, ParamValues> Registry::parse_spec(std::string_view spec) const {
  const auto colon = spec.find(':');
  const PolicyInfo& info = find(spec.substr(0, colon));
  const std::string_view params = colon == std::string_view::npos ? std::string_view{} : spec.substr(colon + 1);
  if (colon != std::string_view::npos && params.empty())
    throw PolicyError("policy '" + info.name + "': nothing after ':' (give key=value,... or no ':')");
  return {&info, parse_params(info, params)};
}

std::unique_ptr<Policy> Registry::create(std::string_view spec) const {
  const auto [info, values] = parse_spec(spec);
  return info->make(values);
}

std::string Registry::help() const {
  std::ostringstream o;
  for (const auto& e : entries_) {
    o << e.name << (e.name == default_policy ? "  (default)" : "") << "\n  " << e.description << "\n";
    if (e.params.empty()) o << "  parameters: none\n";
    for (const auto& p : e.params) o << "  " << p.describe() << "\n";
    o << "  granularity: " << e.granularity << "\n  deterministic: " << e.determinism << "\n";
  }
  o << "Give parameters as NAME:key=value,key=value (e.g. timestamp-resplit:quantum_ms=5,min_rows=4).\n";
  return o.str();
}

std::string Registry::markdown() const {
  auto cell = [](std::string t) {  // a table cell: its pipes escaped
    for (std::size_t i = 0; (i = t.find('|', i)) != std::string::npos; i += 2) t.replace(i, 1, "\\|");
    return t;
  };
  auto yes = [](bool b) { return b ? "yes" : "no"; };
  std::ostringstream o;
  o << "| policy | what it does | parameters | bands | splits | deterministic | keeps state | spawns | granularity | "
       "assignment | locking contract | origin |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& e : entries_) {
    std::string params;
    for (const auto& p : e.params) params += (params.empty() ? "" : "; ") + ("`" + p.describe() + "`");
    const auto& t = e.traits;
    o << "| `" << e.name << "`" << (e.name == default_policy ? " (default)" : "") << " | " << cell(e.description)
      << " | " << (params.empty() ? "none" : cell(params)) << " | " << yes(t.bands) << " | " << yes(t.splits) << " | "
      << yes(t.deterministic) << " | " << yes(t.keeps_state) << " | " << yes(t.spawns) << " | " << cell(e.granularity)
      << " | " << cell(e.determinism) << " | " << cell(e.locking) << " | " << cell(e.origin) << " |\n";
  }
  return o.str();
}

std::vector<std::string> Registry::contract_specs() const {
  std::vector<std::string> out = names();
  for (const auto& e : entries_)
    for (const auto& s : e.traits.stress) out.push_back(e.name + ":" + s);
  return out;
}

}  // namespace parz::sched
