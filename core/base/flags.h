// Command-line flags of the astroconv programs: "--name value", "--name=value" and boolean
// "--name". Every flag a command accepts is declared, so a typo is an error, not a silent no-op.
#ifndef ASTROCONV_CORE_BASE_FLAGS_H_
#define ASTROCONV_CORE_BASE_FLAGS_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace astroconv {

struct FlagSpec {
  std::string name;  // without the dashes
  bool takes_value = true;
  std::string help;
};

class Flags {
 public:
  // Error: INVALID_ARGUMENT naming the unknown flag, the flag without a value, or the repeated
  // flag. Arguments that do not start with "--" are positional.
  static absl::StatusOr<Flags> Parse(const std::string& command,
                                     const std::vector<std::string>& args,
                                     const std::vector<FlagSpec>& specs);

  bool Has(const std::string& name) const { return values_.count(name) > 0; }
  std::string Get(const std::string& name, const std::string& fallback = "") const;
  // Errors: INVALID_ARGUMENT "--name: 'x' is not an integer in [lo, hi]" and the like.
  absl::StatusOr<long long> Int(const std::string& name, long long fallback, long long lo,
                                long long hi) const;
  absl::StatusOr<std::uint64_t> UInt64(const std::string& name, std::uint64_t fallback) const;
  absl::StatusOr<double> Double(const std::string& name, double fallback, double lo,
                                double hi) const;
  const std::vector<std::string>& positional() const { return positional_; }

  // Fills every flag of `specs` not given on the command line from the environment variable
  // PREFIX + the name upper-cased with '-' as '_' (e.g. ASTROCONV_ + "metrics-listen" ->
  // ASTROCONV_METRICS_LISTEN), as containers expect; command-line flags win. A boolean flag is
  // set by "1", "true" or "yes". Returns the variables used, for the startup log.
  std::vector<std::string> FillFromEnvironment(const std::vector<FlagSpec>& specs,
                                               const std::string& prefix);

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

// "usage" text listing the flags.
std::string FlagHelp(const std::vector<FlagSpec>& specs);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_BASE_FLAGS_H_
