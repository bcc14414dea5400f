#include "core/model/model_bundle.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "absl/strings/str_format.h"
#include "core/base/checksum.h"
#include "core/base/status_macros.h"

namespace astroconv {
namespace {

constexpr char kMagic[8] = {'A', 'C', 'B', 'U', 'N', 'D', 'L', 'E'};

// Appends little-endian values (the x86-64 and ARM64 byte order) to a byte string.
class Writer {
 public:
  template <typename T>
  void Put(T v) {
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void PutString(const std::string& s) {
    Put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    out_ += s;
  }
  template <typename T>
  void PutArray(const T* data, size_t n) {
    out_.append(reinterpret_cast<const char*>(data), n * sizeof(T));
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

// Reads what Writer wrote, naming the field when the bytes run out or a value is impossible.
class Reader {
 public:
  Reader(const std::string& bytes, size_t end, std::string path)
      : b_(bytes), end_(end), path_(std::move(path)) {}

  template <typename T>
  absl::Status Get(T& v, const char* field) {
    if (pos_ + sizeof(T) > end_) return Truncated(field);
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return absl::OkStatus();
  }
  absl::Status GetString(std::string& s, const char* field) {
    std::uint32_t n = 0;
    ASTROCONV_RETURN_IF_ERROR(Get(n, field));
    if (pos_ + n > end_) return Truncated(field);
    s.assign(b_.data() + pos_, n);
    pos_ += n;
    return absl::OkStatus();
  }
  template <typename T>
  absl::Status GetArray(std::vector<T>& v, size_t n, const char* field) {
    if (n > (end_ - pos_) / sizeof(T)) return Truncated(field);
    v.resize(n);
    if (n) std::memcpy(static_cast<void*>(v.data()), b_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return absl::OkStatus();
  }
  absl::Status Bad(const std::string& what) const {
    return absl::DataLossError(absl::StrFormat("bundle %s: %s", path_, what));
  }
  bool AtEnd() const { return pos_ == end_; }

 private:
  absl::Status Truncated(const char* field) const {
    return absl::DataLossError(absl::StrFormat("bundle %s: truncated in field '%s'", path_, field));
  }
  const std::string& b_;
  size_t end_;
  size_t pos_ = 0;
  std::string path_;
};

// Appends the checksum and writes to a temporary name, then renames: a reader (the server's
// reload) never sees half a file.
absl::Status WriteWithChecksum(Writer& w, const std::string& path) {
  Fnv1a64 h;
  h.Update(w.bytes());
  w.Put<std::uint64_t>(h.value());
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", tmp));
    out.write(w.bytes().data(), static_cast<std::streamsize>(w.bytes().size()));
    if (!out) return absl::DataLossError(absl::StrFormat("%s: write failed", tmp));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrFormat("%s: %s", path, ec.message()));
  return absl::OkStatus();
}

// Reads a whole file and verifies its magic and checksum trailer.
absl::StatusOr<std::string> ReadVerified(const std::string& path, const char magic[8],
                                         const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrFormat("%s %s: cannot open", what, path));
  std::stringstream ss;
  ss << in.rdbuf();
  std::string bytes = ss.str();
  if (bytes.size() < 8 + 4 + 8 || std::memcmp(bytes.data(), magic, 8) != 0) {
    return absl::DataLossError(
        absl::StrFormat("%s %s: not an astroconv %s (bad magic)", what, path, what));
  }
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  Fnv1a64 h;
  h.Update(bytes.data(), bytes.size() - 8);
  if (h.value() != stored) {
    return absl::DataLossError(
        absl::StrFormat("%s %s: checksum mismatch (truncated or corrupt file)", what, path));
  }
  return bytes;
}

constexpr char kShardMagic[8] = {'A', 'C', 'M', 'O', 'D', 'E', 'L', 'S'};

// The oldest bundle format that holds `i`: 6 for the stacked set's MLP, else 5, so that builds
// that read format 5 read every bundle that does not need 6.
std::uint32_t FormatFor(const BundleInfo& i) { return IsStacked(i.features.set) ? 6u : 5u; }

// The fields of BundleInfo in the file order of FormatFor(i).
void PutInfo(Writer& w, const BundleInfo& i) {
  w.PutString(i.layout);
  w.PutString(std::string(ScenarioName(i.scenario)));
  w.Put<double>(i.encoding.clockwise);
  w.Put<double>(i.encoding.counter_clockwise);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(i.features.set));
  w.Put<double>(i.features.clearance_clip_mm);
  w.Put<double>(i.features.collision.buffer_mm);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(i.hyper.entries().size()));
  for (const auto& [nt, h] : i.hyper.entries()) {
    w.Put<std::int32_t>(nt);
    w.Put<double>(h.omega1);
    w.Put<double>(h.sigma);
  }
  w.PutString(i.calibration);
  w.PutString(i.training_data);
  w.PutString(i.training_checksum);
  w.Put<std::int32_t>(i.training_runs);
  w.Put<std::int32_t>(i.calibration_runs);
  w.PutString(i.command);
  w.PutString(i.created_utc);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(i.teachers.size()));
  for (const std::string& t : i.teachers) w.PutString(t);
  w.Put<double>(i.teacher_c);
  w.Put<double>(i.teacher_epsilon);
  w.PutString(i.teacher_fit);
  w.Put<std::int32_t>(i.teacher_fit_runs);
  w.PutString(i.teacher_fit_checksum);
  w.Put<double>(i.teacher_lambda);
  if (FormatFor(i) < 6) return;
  // Version 6: the stacked set's MLP.
  const StackedMlp* stack = i.features.stack.get();
  w.PutString(stack->pool_checksum);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(stack->mlp.sizes.size()));
  w.PutArray(stack->mlp.sizes.data(), stack->mlp.sizes.size());
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(stack->mlp.params.size()));
  w.PutArray(stack->mlp.params.data(), stack->mlp.params.size());
}

// The fields of BundleInfo in file order (version 1 files have no feature set).
absl::Status GetInfo(Reader& r, std::uint32_t version, BundleInfo& i) {
  std::string scenario;
  ASTROCONV_RETURN_IF_ERROR(r.GetString(i.layout, "layout"));
  ASTROCONV_RETURN_IF_ERROR(r.GetString(scenario, "scenario"));
  auto sc = ParseScenario(scenario);
  if (!sc.ok()) return r.Bad("bad scenario '" + scenario + "'");
  i.scenario = *sc;
  ASTROCONV_RETURN_IF_ERROR(r.Get(i.encoding.clockwise, "parity_encoding"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(i.encoding.counter_clockwise, "parity_encoding"));
  if (version >= 2) {
    std::uint32_t set = 0;
    ASTROCONV_RETURN_IF_ERROR(r.Get(set, "feature_set"));
    const FeatureSet last = version >= 6 ? FeatureSet::kStacked : FeatureSet::kRing;
    if (set > static_cast<std::uint32_t>(last)) return r.Bad("bad feature set");
    i.features.set = static_cast<FeatureSet>(set);
    ASTROCONV_RETURN_IF_ERROR(r.Get(i.features.clearance_clip_mm, "clearance_clip_mm"));
    ASTROCONV_RETURN_IF_ERROR(r.Get(i.features.collision.buffer_mm, "collision_buffer_mm"));
    if (!(i.features.clearance_clip_mm > 0.0) || !(i.features.collision.buffer_mm >= 0.0)) {
      return r.Bad("bad clearance clip or collision buffer");
    }
  }
  std::uint32_t n_hyper = 0;
  ASTROCONV_RETURN_IF_ERROR(r.Get(n_hyper, "hyperparameters"));
  if (n_hyper > 64) return r.Bad("bad hyperparameter count");
  std::map<int, Hyper> hyper;
  for (std::uint32_t k = 0; k < n_hyper; ++k) {
    std::int32_t nt = 0;
    Hyper v;
    ASTROCONV_RETURN_IF_ERROR(r.Get(nt, "hyperparameters"));
    ASTROCONV_RETURN_IF_ERROR(r.Get(v.omega1, "hyperparameters"));
    ASTROCONV_RETURN_IF_ERROR(r.Get(v.sigma, "hyperparameters"));
    hyper[nt] = v;
  }
  i.hyper = HyperTable(std::move(hyper));
  ASTROCONV_RETURN_IF_ERROR(r.GetString(i.calibration, "calibration"));
  ASTROCONV_RETURN_IF_ERROR(r.GetString(i.training_data, "training_data"));
  ASTROCONV_RETURN_IF_ERROR(r.GetString(i.training_checksum, "training_checksum"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(i.training_runs, "training_runs"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(i.calibration_runs, "calibration_runs"));
  ASTROCONV_RETURN_IF_ERROR(r.GetString(i.command, "command"));
  ASTROCONV_RETURN_IF_ERROR(r.GetString(i.created_utc, "created_utc"));
  if (version >= 4) {
    std::uint32_t teachers = 0;
    ASTROCONV_RETURN_IF_ERROR(r.Get(teachers, "teachers"));
    if (teachers > 1024) return r.Bad("bad teacher count");
    i.teachers.resize(teachers);
    for (std::string& t : i.teachers) ASTROCONV_RETURN_IF_ERROR(r.GetString(t, "teachers"));
    ASTROCONV_RETURN_IF_ERROR(r.Get(i.teacher_c, "teacher_c"));
    ASTROCONV_RETURN_IF_ERROR(r.Get(i.teacher_epsilon, "teacher_epsilon"));
    if (!(i.teacher_c >= 0.0) || !(i.teacher_epsilon >= 0.0) || !std::isfinite(i.teacher_c) ||
        !std::isfinite(i.teacher_epsilon)) {
      return r.Bad("bad teacher C or tube");
    }
    if (!i.teachers.empty()) i.teacher_fit = "svr";
  }
  if (version >= 5) {
    ASTROCONV_RETURN_IF_ERROR(r.GetString(i.teacher_fit, "teacher_fit"));
    ASTROCONV_RETURN_IF_ERROR(r.Get(i.teacher_fit_runs, "teacher_fit_runs"));
    ASTROCONV_RETURN_IF_ERROR(r.GetString(i.teacher_fit_checksum, "teacher_fit_checksum"));
    ASTROCONV_RETURN_IF_ERROR(r.Get(i.teacher_lambda, "teacher_lambda"));
    if (i.teacher_fit != "" && i.teacher_fit != "svr" && i.teacher_fit != "ridge")
      return r.Bad("bad teacher fit '" + i.teacher_fit + "'");
    if (i.teacher_fit_runs < 0 || !(i.teacher_lambda >= 0.0) || !std::isfinite(i.teacher_lambda))
      return r.Bad("bad ridge fit runs or lambda");
  }
  if (version >= 6) {
    auto stack = std::make_shared<StackedMlp>();
    std::uint32_t layers = 0, params = 0;
    ASTROCONV_RETURN_IF_ERROR(r.GetString(stack->pool_checksum, "stack_pool_checksum"));
    ASTROCONV_RETURN_IF_ERROR(r.Get(layers, "stack_layers"));
    if (IsStacked(i.features.set) != (layers != 0)) return r.Bad("stacked MLP layers");
    if (layers > 64) return r.Bad("bad stacked MLP layer count");
    if (layers != 0) {
      ASTROCONV_RETURN_IF_ERROR(r.GetArray(stack->mlp.sizes, layers, "stack_layers"));
      for (int n : stack->mlp.sizes) {
        if (n < 1 || n > 65536) return r.Bad("bad stacked MLP layer width");
      }
      ASTROCONV_RETURN_IF_ERROR(r.Get(params, "stack_params"));
      if (stack->mlp.sizes.size() < 2 || stack->mlp.sizes.back() != 1 ||
          params != Mlp::ParamCount(stack->mlp.sizes))
        return r.Bad("stacked MLP parameters do not match its layers");
      ASTROCONV_RETURN_IF_ERROR(r.GetArray(stack->mlp.params, params, "stack_params"));
      for (float v : stack->mlp.params) {
        if (!std::isfinite(v)) return r.Bad("a stacked MLP parameter is not finite");
      }
      i.features.stack = std::move(stack);
    }
  } else if (IsStacked(i.features.set)) {
    return r.Bad("bad feature set");
  }
  return absl::OkStatus();
}

void PutModel(Writer& w, const RobotModel& m) {
  w.Put<std::int32_t>(m.robot);
  w.Put<std::int32_t>(m.neighbourhood_type);
  w.Put<double>(m.hyper.omega1);
  w.Put<double>(m.hyper.sigma);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(m.neighbourhood.size()));
  w.PutArray(m.neighbourhood.data(), m.neighbourhood.size());
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(m.svm.dimension));
  w.PutArray(m.scaling.min.data(), m.scaling.min.size());
  w.PutArray(m.scaling.max.data(), m.scaling.max.size());
  w.Put<double>(m.svm.gamma);
  w.Put<double>(m.svm.rho);
  w.Put<double>(m.platt.a);
  w.Put<double>(m.platt.b);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(m.svm.sv_rows.size()));
  w.PutArray(m.svm.sv_rows.data(), m.svm.sv_rows.size());
  w.PutArray(m.svm.coef.data(), m.svm.coef.size());
}

// One model, robot `k` of `robots`, its support vectors indexing `runs` runs.
absl::Status GetModel(Reader& r, const BundleInfo& i, int k, std::uint32_t robots,
                      std::uint32_t runs, RobotModel& m) {
  std::uint32_t hood = 0, dim = 0, nsv = 0;
  const std::string where = absl::StrFormat("model %d", k);
  ASTROCONV_RETURN_IF_ERROR(r.Get(m.robot, "model.robot"));
  if (m.robot != k) return r.Bad(where + ": robot id out of order");
  ASTROCONV_RETURN_IF_ERROR(r.Get(m.neighbourhood_type, "model.neighbourhood_type"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(m.hyper.omega1, "model.omega1"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(m.hyper.sigma, "model.sigma"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(hood, "model.neighbourhood"));
  if (hood == 0 || hood > 64) return r.Bad(where + ": bad neighbourhood size");
  ASTROCONV_RETURN_IF_ERROR(r.GetArray(m.neighbourhood, hood, "model.neighbourhood"));
  for (int id : m.neighbourhood) {
    if (id < 0 || id >= static_cast<int>(robots))
      return r.Bad(where + ": neighbour id out of range");
  }
  ASTROCONV_RETURN_IF_ERROR(r.Get(dim, "model.dimension"));
  const std::uint32_t per_robot = i.scenario == Scenario::kGeneralized ? 3 : 2;
  if (dim != static_cast<std::uint32_t>(FeatureDimension(
                 i.features.set, static_cast<int>(per_robot), static_cast<int>(hood))))
    return r.Bad(where + ": dimension does not match the neighbourhood");
  m.svm.dimension = static_cast<int>(dim);
  ASTROCONV_RETURN_IF_ERROR(r.GetArray(m.scaling.min, dim, "model.scaling_min"));
  ASTROCONV_RETURN_IF_ERROR(r.GetArray(m.scaling.max, dim, "model.scaling_max"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(m.svm.gamma, "model.gamma"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(m.svm.rho, "model.rho"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(m.platt.a, "model.platt_a"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(m.platt.b, "model.platt_b"));
  if (!(m.svm.gamma > 0) || !std::isfinite(m.svm.rho) || !std::isfinite(m.platt.a) ||
      !std::isfinite(m.platt.b)) {
    return r.Bad(where + ": gamma, rho or calibration is not a finite number");
  }
  ASTROCONV_RETURN_IF_ERROR(r.Get(nsv, "model.support_vectors"));
  ASTROCONV_RETURN_IF_ERROR(r.GetArray(m.svm.sv_rows, nsv, "model.support_vector_runs"));
  ASTROCONV_RETURN_IF_ERROR(r.GetArray(m.svm.coef, nsv, "model.coefficients"));
  for (double& c : m.svm.coef) c = ServedPrecision(c);
  for (int run : m.svm.sv_rows) {
    if (run < 0 || run >= static_cast<int>(runs))
      return r.Bad(where + ": support vector run out of range");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ModelBundle> ModelBundle::Build(BundleInfo info, const SupportVectorRuns& training,
                                               std::vector<RobotModel> models, LayoutNames names) {
  const int robots = static_cast<int>(training.bases.size());
  if (static_cast<int>(models.size()) != robots) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%d models for %d robots", models.size(), robots));
  }
  ModelBundle b;
  b.info_ = std::move(info);
  b.format_version_ = FormatFor(b.info_);
  b.bases_ = training.bases;
  b.names_ = std::move(names);
  if (auto s = b.InitNames(); !s.ok()) return absl::InvalidArgumentError(s.message());
  // The runs any model refers to, in increasing order, and each model's rows remapped.
  std::map<int, int> compact;
  for (size_t i = 0; i < models.size(); ++i) {
    if (models[i].robot != static_cast<int>(i))
      return absl::InvalidArgumentError(
          absl::StrFormat("model %d is robot %d's", i, models[i].robot));
    for (int run : models[i].svm.sv_rows) compact.emplace(run, 0);
  }
  int next = 0;
  for (auto& [run, idx] : compact) {
    idx = next++;
    b.run_source_.push_back(run);
    for (int k = 0; k < robots; ++k) {
      b.run_targets_.push_back(training.target(run, k));
      b.run_parity_.push_back(static_cast<std::uint8_t>(training.parity(run, k)));
    }
  }
  for (auto& m : models) {
    for (int& run : m.svm.sv_rows) run = compact[run];
    for (double& c : m.svm.coef) c = ServedPrecision(c);
  }
  b.models_ = std::move(models);
  ASTROCONV_RETURN_IF_ERROR(b.InitFeatures());
  return b;
}

absl::Status ModelBundle::Save(const std::string& path) const {
  Writer w;
  w.PutArray(kMagic, 8);
  w.Put<std::uint32_t>(FormatFor(info_));
  PutInfo(w, info_);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(bases_.size()));
  w.PutArray(bases_.data(), bases_.size());
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(names_.positioner_ids.size()));
  for (size_t k = 0; k < names_.positioner_ids.size(); ++k) {
    w.Put<std::int32_t>(names_.positioner_ids[k]);
    w.PutString(names_.hole_ids[k]);
  }
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(names_.fiducials.size()));
  for (const Fiducial& f : names_.fiducials) {
    w.Put<double>(f.position.x);
    w.Put<double>(f.position.y);
    w.PutString(f.name);
  }
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(run_source_.size()));
  w.PutArray(run_source_.data(), run_source_.size());
  w.PutArray(run_targets_.data(), run_targets_.size());
  w.PutArray(run_parity_.data(), run_parity_.size());
  for (const RobotModel& m : models_) PutModel(w, m);
  return WriteWithChecksum(w, path);
}

absl::StatusOr<ModelBundle> ModelBundle::Load(const std::string& path) {
  ASTROCONV_ASSIGN_OR_RETURN(auto read, ReadVerified(path, kMagic, "bundle"));
  const std::string& bytes = read;
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  Reader r(bytes, bytes.size() - 8, path);
  char magic[8];
  for (char& c : magic) ASTROCONV_RETURN_IF_ERROR(r.Get(c, "magic"));
  std::uint32_t version = 0;
  ASTROCONV_RETURN_IF_ERROR(r.Get(version, "format_version"));
  if (version < 1 || version > kBundleFormatVersion) {
    return absl::FailedPreconditionError(
        absl::StrFormat("bundle %s: format version %d; this astroconv reads versions 1 to %d", path,
                        version, kBundleFormatVersion));
  }
  ModelBundle b;
  b.format_version_ = version;
  ASTROCONV_RETURN_IF_ERROR(GetInfo(r, version, b.info_));
  const BundleInfo& i = b.info_;
  std::uint32_t robots = 0;
  ASTROCONV_RETURN_IF_ERROR(r.Get(robots, "robots"));
  if (robots == 0 || robots > 1'000'000) return r.Bad("bad robot count");
  ASTROCONV_RETURN_IF_ERROR(r.GetArray(b.bases_, robots, "bases"));
  if (version >= 3) {
    std::uint32_t named = 0, fiducials = 0;
    ASTROCONV_RETURN_IF_ERROR(r.Get(named, "named_robots"));
    if (named != 0 && named != robots) return r.Bad("names for some robots only");
    b.names_.positioner_ids.resize(named);
    b.names_.hole_ids.resize(named);
    for (std::uint32_t k = 0; k < named; ++k) {
      ASTROCONV_RETURN_IF_ERROR(r.Get(b.names_.positioner_ids[k], "positioner_id"));
      ASTROCONV_RETURN_IF_ERROR(r.GetString(b.names_.hole_ids[k], "hole_id"));
    }
    ASTROCONV_RETURN_IF_ERROR(r.Get(fiducials, "fiducials"));
    if (fiducials > 1'000'000) return r.Bad("bad fiducial count");
    for (std::uint32_t k = 0; k < fiducials; ++k) {
      Fiducial f;
      f.id = static_cast<int>(k);
      ASTROCONV_RETURN_IF_ERROR(r.Get(f.position.x, "fiducial_x"));
      ASTROCONV_RETURN_IF_ERROR(r.Get(f.position.y, "fiducial_y"));
      ASTROCONV_RETURN_IF_ERROR(r.GetString(f.name, "fiducial_name"));
      b.names_.fiducials.push_back(std::move(f));
    }
    if (auto s = b.InitNames(); !s.ok()) return r.Bad(std::string(s.message()));
  }
  std::uint32_t runs = 0;
  ASTROCONV_RETURN_IF_ERROR(r.Get(runs, "runs"));
  ASTROCONV_RETURN_IF_ERROR(r.GetArray(b.run_source_, runs, "run_source"));
  ASTROCONV_RETURN_IF_ERROR(
      r.GetArray(b.run_targets_, static_cast<size_t>(runs) * robots, "run_targets"));
  ASTROCONV_RETURN_IF_ERROR(
      r.GetArray(b.run_parity_, static_cast<size_t>(runs) * robots, "run_parity"));
  for (std::uint8_t p : b.run_parity_) {
    if (p > 1) return r.Bad("run parity is not 0 or 1");
  }
  b.models_.resize(robots);
  for (std::uint32_t k = 0; k < robots; ++k) {
    ASTROCONV_RETURN_IF_ERROR(GetModel(r, i, static_cast<int>(k), robots, runs, b.models_[k]));
  }
  if (!r.AtEnd()) return r.Bad("unexpected bytes after the last model");
  b.checksum_ = HashHex(stored);
  if (auto s = b.InitFeatures(); !s.ok())
    return absl::DataLossError(absl::StrFormat("%s: %s", path, s.message()));
  return b;
}

absl::Status ModelBundle::InitNames() {
  robot_of_positioner_.clear();
  const size_t n = names_.positioner_ids.size();
  if (n != 0 && n != bases_.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("positioner ids for %d of %d robots", n, bases_.size()));
  }
  if (names_.hole_ids.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%d hole ids for %d positioner ids", names_.hole_ids.size(), n));
  }
  for (size_t k = 0; k < n; ++k) {
    const int id = names_.positioner_ids[k];
    if (id <= 0) return absl::InvalidArgumentError(absl::StrFormat("positioner id %d", id));
    if (!robot_of_positioner_.emplace(id, static_cast<int>(k)).second) {
      return absl::InvalidArgumentError(absl::StrFormat("positioner id %d appears twice", id));
    }
  }
  for (size_t k = 0; k < names_.fiducials.size(); ++k) {
    Fiducial& f = names_.fiducials[k];
    f.id = static_cast<int>(k);
    if (!std::isfinite(f.position.x) || !std::isfinite(f.position.y)) {
      return absl::InvalidArgumentError(absl::StrFormat("fiducial %d is not finite", k));
    }
  }
  return absl::OkStatus();
}

int ModelBundle::RobotOfPositioner(int positioner_id) const {
  auto it = robot_of_positioner_.find(positioner_id);
  return it == robot_of_positioner_.end() ? -1 : it->second;
}

absl::StatusOr<FocalPlane> ModelBundle::Layout() const {
  std::vector<RobotSite> sites(bases_.size());
  for (size_t k = 0; k < sites.size(); ++k) {
    sites[k].base = bases_[k];
    if (names_.named()) {
      sites[k].positioner_id = names_.positioner_ids[k];
      sites[k].hole_id = names_.hole_ids[k];
    }
  }
  return FocalPlane::FromSites(info_.layout, kDefaultPitchMm, std::move(sites), names_.fiducials);
}

long ModelBundle::support_vectors() const {
  long n = 0;
  for (const auto& m : models_) n += static_cast<long>(m.svm.sv_rows.size());
  return n;
}

absl::Status ModelBundle::InitFeatures() {
  auto plane = FocalPlane::FromBases(info_.layout, bases_);
  if (!plane.ok())
    return absl::DataLossError(
        absl::StrFormat("bundle: bad robot bases: %s", plane.status().message()));
  features_ = std::make_shared<const FeatureBuilder>(
      *plane, info_.scenario == Scenario::kGeneralized, info_.encoding, info_.features);
  if (absl::Status s = features_->CheckStacked(); !s.ok())
    return absl::DataLossError(absl::StrFormat("bundle: %s", s.message()));
  for (const RobotModel& m : models_) {
    if (features_->Neighbourhood(m.robot) != m.neighbourhood ||
        features_->Dimension(m.robot) != m.svm.dimension) {
      return absl::DataLossError(absl::StrFormat(
          "bundle: model %d: its neighbourhood does not match the layout", m.robot));
    }
  }
  return absl::OkStatus();
}

std::vector<double> ModelBundle::SupportVectorFeatures(int robot) const {
  const RobotModel& m = model(robot);
  const FeatureBuilder& fb = features();
  const size_t d = static_cast<size_t>(m.svm.dimension);
  std::vector<double> out(m.svm.sv_rows.size() * d);
  std::vector<Vec2> targets(bases_.size());
  std::vector<Parity> parity(bases_.size());
  for (size_t k = 0; k < m.svm.sv_rows.size(); ++k) {
    const int run = m.svm.sv_rows[k];
    for (int id : fb.Reads(robot)) {
      targets[static_cast<size_t>(id)] = run_target(run, id);
      parity[static_cast<size_t>(id)] = run_parity(run, id);
    }
    fb.Raw(robot, targets.data(), parity.data(), &out[k * d]);
    fb.Scale(robot, m.scaling, &out[k * d]);
    for (size_t j = 0; j < d; ++j) out[k * d + j] = ServedFeature(out[k * d + j]);
  }
  return out;
}

double ModelBundle::Decision(int robot, const Vec2* targets, const Parity* parity) const {
  const RobotModel& m = model(robot);
  const FeatureBuilder& fb = features();
  std::vector<double> x(static_cast<size_t>(m.svm.dimension));
  fb.Raw(robot, targets, parity, x.data());
  fb.Scale(robot, m.scaling, x.data());
  const std::vector<double> sv = SupportVectorFeatures(robot);
  return DecisionValue(m.svm, sv.data(), x.data());
}

absl::Status SaveModelShard(const ModelShard& shard, const std::string& path) {
  Writer w;
  w.PutArray(kShardMagic, 8);
  w.Put<std::uint32_t>(FormatFor(shard.info) - 2);  // shard version v holds bundle v + 2's info
  PutInfo(w, shard.info);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(shard.robots));
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(shard.first_robot));
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(shard.models.size()));
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(shard.dataset_runs));
  for (const RobotModel& m : shard.models) PutModel(w, m);
  return WriteWithChecksum(w, path);
}

absl::StatusOr<ModelShard> LoadModelShard(const std::string& path) {
  ASTROCONV_ASSIGN_OR_RETURN(auto bytes, ReadVerified(path, kShardMagic, "model shard"));
  Reader r(bytes, bytes.size() - 8, path);
  char magic[8];
  for (char& c : magic) ASTROCONV_RETURN_IF_ERROR(r.Get(c, "magic"));
  std::uint32_t version = 0;
  ASTROCONV_RETURN_IF_ERROR(r.Get(version, "format_version"));
  if (version < 1 || version > 4) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "model shard %s: format version %d; this astroconv reads versions 1 to 4", path, version));
  }
  ModelShard shard;
  // Shard version 1 holds a bundle version 3's BundleInfo, version 2 a 4's, 3 a 5's, 4 a 6's.
  ASTROCONV_RETURN_IF_ERROR(GetInfo(r, version + 2, shard.info));
  std::uint32_t robots = 0, first = 0, count = 0, runs = 0;
  ASTROCONV_RETURN_IF_ERROR(r.Get(robots, "robots"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(first, "first_robot"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(count, "models"));
  ASTROCONV_RETURN_IF_ERROR(r.Get(runs, "dataset_runs"));
  if (robots == 0 || robots > 1'000'000 || first >= robots || count > robots - first)
    return r.Bad("bad robot range");
  shard.robots = static_cast<int>(robots);
  shard.first_robot = static_cast<int>(first);
  shard.dataset_runs = static_cast<int>(runs);
  shard.models.resize(count);
  for (std::uint32_t k = 0; k < count; ++k) {
    ASTROCONV_RETURN_IF_ERROR(
        GetModel(r, shard.info, static_cast<int>(first + k), robots, runs, shard.models[k]));
  }
  if (!r.AtEnd()) return r.Bad("unexpected bytes after the last model");
  return shard;
}

}  // namespace astroconv
