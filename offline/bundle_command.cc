// astroconv bundle inspect|export-libsvm: look into a model bundle.
#include <cstdio>
#include <filesystem>
#include <map>

#include "absl/strings/str_format.h"
#include "core/json_writer.h"
#include "core/libsvm_export.h"
#include "core/model_bundle.h"
#include "offline/commands.h"
#include "offline/common.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv bundle inspect BUNDLE [--json]\n"
    "       astroconv bundle export-libsvm BUNDLE --robot ID --out FILE";

int Inspect(const std::vector<std::string>& args) {
  Flags flags;
  int code = 0;
  const std::string cmd = "bundle inspect";
  if (!ParseOrHelp(cmd, "astroconv bundle inspect BUNDLE [--json]", args, {{"json", false, "print JSON"}}, flags, code)) return code;
  if (flags.positional().size() != 1) return ReportError(cmd, absl::InvalidArgumentError("give exactly one BUNDLE"));
  const std::string path = flags.positional()[0];
  auto b = ModelBundle::Load(path);
  if (!b.ok()) return ReportError(cmd, b.status());
  const BundleInfo& i = b->info();
  std::map<int, int> nt;
  for (int r = 0; r < b->robots(); ++r) ++nt[b->model(r).neighbourhood_type];
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("bundle").String(path)
        .Key("format_version").Int(b->format_version())
        .Key("checksum").String(b->checksum())
        .Key("bytes").Int(static_cast<int64_t>(std::filesystem::file_size(path)))
        .Key("layout").String(i.layout)
        .Key("scenario").String(ScenarioName(i.scenario))
        .Key("robots").Int(b->robots())
        .Key("support_vectors").Int(b->support_vectors())
        .Key("stored_runs").Int(b->stored_runs())
        .Key("parity_encoding").BeginArray().Double(i.encoding.clockwise).Double(i.encoding.counter_clockwise).EndArray()
        .Key("features").String(FeatureSetName(i.features.set))
        .Key("clearance_clip_mm").Double(i.features.clearance_clip_mm)
        .Key("hyperparameters").BeginObject();
    for (const auto& [t, h] : i.hyper.entries()) {
      w.Key(absl::StrFormat("%d", t)).BeginObject().Key("omega1").Double(h.omega1).Key("sigma").Double(h.sigma).EndObject();
    }
    w.EndObject().Key("neighbourhood_types").BeginObject();
    for (auto [t, c] : nt) w.Key(absl::StrFormat("%d", t)).Int(c);
    w.EndObject()
        .Key("calibration").String(i.calibration)
        .Key("training_data").String(i.training_data)
        .Key("training_checksum").String(i.training_checksum)
        .Key("training_runs").Int(i.training_runs)
        .Key("calibration_runs").Int(i.calibration_runs)
        .Key("command").String(i.command)
        .Key("created_utc").String(i.created_utc)
        .EndObject();
    std::printf("%s\n", w.str().c_str());
    return kExitOk;
  }
  std::printf("%s: astroconv model bundle v%u, checksum %s\n", path.c_str(), b->format_version(), b->checksum().c_str());
  std::printf("layout %s, %s scenario, %d robots, %ld support vectors over %d stored runs\n", i.layout.c_str(),
              std::string(ScenarioName(i.scenario)).c_str(), b->robots(), b->support_vectors(), b->stored_runs());
  std::printf("features: %s", std::string(FeatureSetName(i.features.set)).c_str());
  if (i.features.set == FeatureSet::kClearance) std::printf(" (clearances clipped to %.3g mm)", i.features.clearance_clip_mm);
  std::printf("\n");
  for (const auto& [t, h] : i.hyper.entries()) std::printf("  NT%d: omega1 %.4g, sigma %.4g (%d robots)\n", t, h.omega1, h.sigma, nt.count(t) ? nt.at(t) : 0);
  std::printf("trained on %s (outcome checksum %s): %d runs, %d held out for calibration (%s)\n", i.training_data.c_str(),
              i.training_checksum.c_str(), i.training_runs, i.calibration_runs, i.calibration.c_str());
  std::printf("made %s by: %s\n", i.created_utc.c_str(), i.command.c_str());
  return kExitOk;
}

int ExportLibsvm(const std::vector<std::string>& args) {
  Flags flags;
  int code = 0;
  const std::string cmd = "bundle export-libsvm";
  if (!ParseOrHelp(cmd, "astroconv bundle export-libsvm BUNDLE --robot ID --out FILE", args,
                   {{"robot", true, "robot id"}, {"out", true, "libsvm model file to write"}}, flags, code)) return code;
  if (flags.positional().size() != 1 || !flags.Has("robot") || !flags.Has("out")) {
    return ReportError(cmd, absl::InvalidArgumentError("give BUNDLE, --robot ID and --out FILE"));
  }
  auto b = ModelBundle::Load(flags.positional()[0]);
  if (!b.ok()) return ReportError(cmd, b.status());
  auto robot = flags.Int("robot", 0, 0, b->robots() - 1);
  if (!robot.ok()) return ReportError(cmd, robot.status());
  if (auto s = WriteLibsvmModel(*b, static_cast<int>(*robot), flags.Get("out")); !s.ok()) return ReportError(cmd, s);
  std::printf("wrote robot %lld's model (%zu support vectors) to %s\n", *robot, b->model(static_cast<int>(*robot)).svm.coef.size(), flags.Get("out").c_str());
  return kExitOk;
}

}  // namespace

int BundleCommand(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: %s\n", kUsage);
    return args.empty() ? kExitUsage : kExitOk;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "inspect") return Inspect(rest);
  if (args[0] == "export-libsvm") return ExportLibsvm(rest);
  std::fprintf(stderr, "astroconv bundle: unknown action '%s'\nusage: %s\n", args[0].c_str(), kUsage);
  return kExitUsage;
}

}  // namespace astroconv::cli
