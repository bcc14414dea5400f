#include "core/base/flags.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"

namespace astroconv {

absl::StatusOr<Flags> Flags::Parse(const std::string& command, const std::vector<std::string>& args,
                                   const std::vector<FlagSpec>& specs) {
  Flags flags;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg.rfind("--", 0) != 0 || arg == "--") {
      flags.positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2);
    std::string value;
    bool inline_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    const FlagSpec* spec = nullptr;
    for (const auto& s : specs) {
      if (s.name == name) spec = &s;
    }
    if (spec == nullptr) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "unknown flag --%s for '%s' (see astroconv %s --help)", name, command, command));
    }
    if (flags.values_.count(name)) {
      return absl::InvalidArgumentError(absl::StrFormat("flag --%s given twice", name));
    }
    if (spec->takes_value && !inline_value) {
      if (i + 1 >= args.size()) {
        return absl::InvalidArgumentError(absl::StrFormat("flag --%s needs a value", name));
      }
      value = args[++i];
    } else if (!spec->takes_value && inline_value) {
      return absl::InvalidArgumentError(absl::StrFormat("flag --%s takes no value", name));
    }
    flags.values_[name] = value;
  }
  return flags;
}

std::string Flags::Get(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

absl::StatusOr<long long> Flags::Int(const std::string& name, long long fallback, long long lo,
                                     long long hi) const {
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  long long v = 0;
  const std::string& s = it->second;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || v < lo || v > hi) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--%s: '%s' is not an integer in [%d, %d]", name, s, lo, hi));
  }
  return v;
}

absl::StatusOr<std::uint64_t> Flags::UInt64(const std::string& name, std::uint64_t fallback) const {
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  std::uint64_t v = 0;
  const std::string& s = it->second;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--%s: '%s' is not a non-negative integer", name, s));
  }
  return v;
}

absl::StatusOr<double> Flags::Double(const std::string& name, double fallback, double lo,
                                     double hi) const {
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  double v = 0;
  const std::string& s = it->second;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v) || v < lo || v > hi) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--%s: '%s' is not a number in [%g, %g]", name, s, lo, hi));
  }
  return v;
}

std::vector<std::string> Flags::FillFromEnvironment(const std::vector<FlagSpec>& specs,
                                                    const std::string& prefix) {
  std::vector<std::string> used;
  for (const FlagSpec& spec : specs) {
    if (Has(spec.name)) continue;
    std::string var = prefix;
    for (char c : spec.name)
      var += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    const char* value = std::getenv(var.c_str());
    if (value == nullptr) continue;
    const std::string v = value;
    if (!spec.takes_value) {
      if (v == "1" || v == "true" || v == "yes") values_[spec.name] = "";
    } else {
      values_[spec.name] = v;
    }
    used.push_back(var);
  }
  return used;
}

std::string FlagHelp(const std::vector<FlagSpec>& specs) {
  std::string out;
  for (const auto& s : specs) {
    out += absl::StrFormat("  --%-22s %s\n", s.name + (s.takes_value ? " V" : ""), s.help);
  }
  return out;
}

}  // namespace astroconv
