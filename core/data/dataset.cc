#include "core/data/dataset.h"

#include <hdf5.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "core/base/checksum.h"
#include "core/base/status_macros.h"

namespace astroconv {
namespace {

// Owns one HDF5 identifier.
class H5Id {
 public:
  H5Id() = default;
  H5Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  H5Id(H5Id&& o) noexcept : id_(std::exchange(o.id_, -1)), close_(o.close_) {}
  H5Id& operator=(H5Id&& o) noexcept {
    if (this != &o) {
      Reset();
      id_ = std::exchange(o.id_, -1);
      close_ = o.close_;
    }
    return *this;
  }
  ~H5Id() { Reset(); }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void Reset() {
    if (id_ >= 0 && close_ != nullptr) close_(id_);
    id_ = -1;
  }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

// HDF5's own error stack goes to stderr by default; astroconv reports its own messages.
void SilenceHdf5() {
  static const bool silenced = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)silenced;
}

absl::Status Corrupt(const std::string& path, const std::string& what) {
  return absl::DataLossError(
      absl::StrFormat("%s: %s (truncated or corrupt dataset file)", path, what));
}

absl::Status WriteStringAttr(hid_t obj, const char* name, const std::string& value) {
  H5Id type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid())
    return absl::InternalError(absl::StrFormat("cannot create attribute %s", name));
  std::string padded = value.empty() ? std::string(1, '\0') : value;
  if (H5Awrite(attr.get(), type.get(), padded.data()) < 0) {
    return absl::InternalError(absl::StrFormat("cannot write attribute %s", name));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadStringAttr(hid_t obj, const char* name, const std::string& path) {
  H5Id attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  if (!attr.valid()) return Corrupt(path, absl::StrFormat("missing attribute '%s'", name));
  H5Id type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0) {
    return Corrupt(path, absl::StrFormat("attribute '%s' is not a fixed-length string", name));
  }
  const size_t size = H5Tget_size(type.get());
  std::string value(size, '\0');
  H5Id mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem.get(), size);
  H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
  if (H5Aread(attr.get(), mem.get(), value.data()) < 0) {
    return Corrupt(path, absl::StrFormat("cannot read attribute '%s'", name));
  }
  value.resize(std::strlen(value.c_str()));
  return value;
}

template <typename T>
absl::Status WriteScalarAttr(hid_t obj, const char* name, hid_t type, T value) {
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id attr(H5Acreate2(obj, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid() || H5Awrite(attr.get(), type, &value) < 0) {
    return absl::InternalError(absl::StrFormat("cannot write attribute %s", name));
  }
  return absl::OkStatus();
}

template <typename T>
absl::StatusOr<T> ReadScalarAttr(hid_t obj, const char* name, hid_t type, const std::string& path) {
  H5Id attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  if (!attr.valid()) return Corrupt(path, absl::StrFormat("missing attribute '%s'", name));
  T value{};
  if (H5Aread(attr.get(), type, &value) < 0) {
    return Corrupt(path, absl::StrFormat("cannot read attribute '%s'", name));
  }
  return value;
}

// Contiguous storage allocated when the file is made, no modification times: after creation,
// writing a run touches only its own bytes, never the file's metadata, so a killed job cannot
// corrupt what it had already written. `fill` zero-fills at creation (the done flags).
absl::StatusOr<H5Id> CreateArray(hid_t loc, const char* name, hid_t type, std::vector<hsize_t> dims,
                                 bool fill) {
  H5Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  H5Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_layout(dcpl.get(), H5D_CONTIGUOUS);
  H5Pset_alloc_time(dcpl.get(), H5D_ALLOC_TIME_EARLY);
  H5Pset_fill_time(dcpl.get(), fill ? H5D_FILL_TIME_ALLOC : H5D_FILL_TIME_NEVER);
  H5Pset_obj_track_times(dcpl.get(), false);
  H5Id ds(H5Dcreate2(loc, name, type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) return absl::InternalError(absl::StrFormat("cannot create dataset %s", name));
  return ds;
}

// Writes `count` rows starting at `row` of a dataset whose rows hold `row_elems` elements.
absl::Status WriteRows(hid_t ds, hid_t mem_type, hsize_t row, hsize_t count, const void* data) {
  H5Id file_space(H5Dget_space(ds), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(file_space.get());
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  H5Sget_simple_extent_dims(file_space.get(), dims.data(), nullptr);
  std::vector<hsize_t> start(dims.size(), 0), cnt = dims;
  start[0] = row;
  cnt[0] = count;
  hsize_t elems = 1;
  for (hsize_t c : cnt) elems *= c;
  if (elems == 0) return absl::OkStatus();
  H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, cnt.data(), nullptr);
  H5Id mem_space(H5Screate_simple(1, &elems, nullptr), H5Sclose);
  if (H5Dwrite(ds, mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, data) < 0) {
    return absl::InternalError("cannot write dataset rows");
  }
  return absl::OkStatus();
}

// Reads a whole dataset, checking its shape.
template <typename T>
absl::Status ReadArray(hid_t loc, const char* name, hid_t mem_type, std::vector<hsize_t> want,
                       std::vector<T>& out, const std::string& path) {
  H5Id ds(H5Dopen2(loc, name, H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) return Corrupt(path, absl::StrFormat("missing dataset '%s'", name));
  H5Id space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(static_cast<size_t>(std::max(rank, 0)));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  if (dims != want) return Corrupt(path, absl::StrFormat("dataset '%s' has the wrong shape", name));
  hsize_t elems = 1;
  for (hsize_t d : dims) elems *= d;
  out.resize(static_cast<size_t>(elems));
  if (elems == 0) return absl::OkStatus();
  if (H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) {
    return Corrupt(path, absl::StrFormat("cannot read dataset '%s'", name));
  }
  return absl::OkStatus();
}

std::uint64_t RunIntegrity(std::uint64_t outcome, const std::int32_t* arrival, const float* fa,
                           const float* fb, size_t robots, std::int32_t steps, std::uint8_t stop,
                           std::int32_t collisions, std::int32_t progressing) {
  Fnv1a64 h;
  h.UpdateValue(outcome);
  h.Update(arrival, robots * sizeof(std::int32_t));
  h.Update(fa, robots * sizeof(float));
  h.Update(fb, robots * sizeof(float));
  h.UpdateValue(steps);
  h.UpdateValue(stop);
  h.UpdateValue(collisions);
  h.UpdateValue(progressing);
  return h.value();
}

struct Layout {
  std::vector<double> bases;
  std::vector<double> fiducials;
};

absl::Status WriteHeader(hid_t file, const DatasetHeader& header) {
  auto check = [](absl::Status s) { return s; };
  for (auto s :
       {WriteStringAttr(file, "format", kDatasetFormatName),
        WriteScalarAttr<std::int32_t>(file, "format_version", H5T_NATIVE_INT32,
                                      kDatasetFormatVersion),
        WriteStringAttr(file, "layout", header.layout),
        WriteStringAttr(file, "scenario", std::string(ScenarioName(header.scenario))),
        WriteScalarAttr<std::int32_t>(file, "constrained_parity", H5T_NATIVE_INT32,
                                      static_cast<std::int32_t>(header.constrained_parity)),
        WriteScalarAttr<std::uint64_t>(file, "seed", H5T_NATIVE_UINT64, header.seed),
        WriteScalarAttr<std::int32_t>(file, "runs", H5T_NATIVE_INT32, header.runs),
        WriteScalarAttr<std::int32_t>(file, "robots", H5T_NATIVE_INT32, header.robots()),
        WriteStringAttr(file, "simulator_params", header.simulator_params),
        WriteStringAttr(file, "sampler", header.sampler),
        WriteStringAttr(file, "source", header.source),
        WriteStringAttr(file, "created_by", header.created_by),
        WriteStringAttr(file, "header_checksum", HashHex(header.Checksum()))}) {
    if (!check(s).ok()) return s;
  }
  if (header.first_run != 0) {
    ASTROCONV_RETURN_IF_ERROR(
        WriteScalarAttr<std::int32_t>(file, "first_run", H5T_NATIVE_INT32, header.first_run));
  }
  H5Id layout(H5Gcreate2(file, "layout", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!layout.valid()) return absl::InternalError("cannot create group layout");
  ASTROCONV_ASSIGN_OR_RETURN(auto bases,
                             CreateArray(layout.get(), "base_mm", H5T_IEEE_F64LE,
                                         {static_cast<hsize_t>(header.bases.size()), 2}, false));
  ASTROCONV_RETURN_IF_ERROR(
      WriteRows(bases.get(), H5T_NATIVE_DOUBLE, 0, header.bases.size(), header.bases.data()));
  ASTROCONV_ASSIGN_OR_RETURN(
      auto fids, CreateArray(layout.get(), "fiducial_mm", H5T_IEEE_F64LE,
                             {static_cast<hsize_t>(header.fiducials.size()), 2}, false));
  return WriteRows(fids.get(), H5T_NATIVE_DOUBLE, 0, header.fiducials.size(),
                   header.fiducials.data());
}

absl::StatusOr<DatasetHeader> ReadHeader(hid_t file, const std::string& path) {
  ASTROCONV_ASSIGN_OR_RETURN(auto format, ReadStringAttr(file, "format", path));
  if (format != kDatasetFormatName) return Corrupt(path, "not an astroconv dataset");
  ASTROCONV_ASSIGN_OR_RETURN(
      auto version, ReadScalarAttr<std::int32_t>(file, "format_version", H5T_NATIVE_INT32, path));
  if (version != kDatasetFormatVersion) {
    return absl::FailedPreconditionError(
        absl::StrFormat("%s: dataset format version %d; this astroconv reads version %d", path,
                        version, kDatasetFormatVersion));
  }
  DatasetHeader h;
  auto layout = ReadStringAttr(file, "layout", path);
  auto scenario = ReadStringAttr(file, "scenario", path);
  auto parity = ReadScalarAttr<std::int32_t>(file, "constrained_parity", H5T_NATIVE_INT32, path);
  auto seed = ReadScalarAttr<std::uint64_t>(file, "seed", H5T_NATIVE_UINT64, path);
  auto runs = ReadScalarAttr<std::int32_t>(file, "runs", H5T_NATIVE_INT32, path);
  auto robots = ReadScalarAttr<std::int32_t>(file, "robots", H5T_NATIVE_INT32, path);
  auto sim = ReadStringAttr(file, "simulator_params", path);
  auto sampler = ReadStringAttr(file, "sampler", path);
  auto source = ReadStringAttr(file, "source", path);
  auto created = ReadStringAttr(file, "created_by", path);
  auto checksum = ReadStringAttr(file, "header_checksum", path);
  for (const absl::Status& s : {layout.status(), scenario.status(), parity.status(), seed.status(),
                                runs.status(), robots.status(), sim.status(), sampler.status(),
                                source.status(), created.status(), checksum.status()}) {
    if (!s.ok()) return s;
  }
  auto sc = ParseScenario(*scenario);
  if (!sc.ok()) return Corrupt(path, "bad scenario attribute");
  if (*parity != 0 && *parity != 1) return Corrupt(path, "bad constrained_parity attribute");
  if (*runs < 0 || *robots < 1) return Corrupt(path, "bad runs/robots attributes");
  h.layout = *layout;
  h.scenario = *sc;
  h.constrained_parity = static_cast<Parity>(*parity);
  h.seed = *seed;
  h.runs = *runs;
  h.simulator_params = *sim;
  h.sampler = *sampler;
  h.source = *source;
  h.created_by = *created;
  if (H5Aexists(file, "first_run") > 0) {
    ASTROCONV_ASSIGN_OR_RETURN(
        auto first, ReadScalarAttr<std::int32_t>(file, "first_run", H5T_NATIVE_INT32, path));
    if (first < 0) return Corrupt(path, "bad first_run attribute");
    h.first_run = first;
  }
  H5Id group(H5Gopen2(file, "layout", H5P_DEFAULT), H5Gclose);
  if (!group.valid()) return Corrupt(path, "missing group 'layout'");
  std::vector<double> bases;
  ASTROCONV_RETURN_IF_ERROR(ReadArray(group.get(), "base_mm", H5T_NATIVE_DOUBLE,
                                      {static_cast<hsize_t>(*robots), 2}, bases, path));
  h.bases.resize(static_cast<size_t>(*robots));
  std::memcpy(static_cast<void*>(h.bases.data()), bases.data(), bases.size() * sizeof(double));
  {
    H5Id ds(H5Dopen2(group.get(), "fiducial_mm", H5P_DEFAULT), H5Dclose);
    if (!ds.valid()) return Corrupt(path, "missing dataset 'fiducial_mm'");
    H5Id space(H5Dget_space(ds.get()), H5Sclose);
    hsize_t dims[2] = {0, 0};
    if (H5Sget_simple_extent_ndims(space.get()) != 2) return Corrupt(path, "bad fiducial_mm shape");
    H5Sget_simple_extent_dims(space.get(), dims, nullptr);
    std::vector<double> f;
    ASTROCONV_RETURN_IF_ERROR(
        ReadArray(group.get(), "fiducial_mm", H5T_NATIVE_DOUBLE, {dims[0], 2}, f, path));
    h.fiducials.resize(static_cast<size_t>(dims[0]));
    if (!f.empty())
      std::memcpy(static_cast<void*>(h.fiducials.data()), f.data(), f.size() * sizeof(double));
  }
  if (HashHex(h.Checksum()) != *checksum) return Corrupt(path, "header checksum mismatch");
  return h;
}

}  // namespace

// ----- DatasetHeader -----

std::uint64_t DatasetHeader::Checksum() const {
  Fnv1a64 h;
  h.UpdateValue(static_cast<std::int32_t>(kDatasetFormatVersion));
  h.Update(layout);
  h.UpdateValue('\0');
  h.Update(ScenarioName(scenario));
  h.UpdateValue(static_cast<std::uint8_t>(constrained_parity));
  h.UpdateValue(seed);
  h.UpdateValue(static_cast<std::int32_t>(runs));
  if (first_run != 0)
    h.UpdateValue(static_cast<std::int32_t>(first_run));  // whole jobs hash as before
  h.UpdateValue(static_cast<std::int32_t>(robots()));
  for (const Vec2& b : bases) {
    h.UpdateValue(b.x);
    h.UpdateValue(b.y);
  }
  h.UpdateValue(static_cast<std::int32_t>(fiducials.size()));
  for (const Vec2& f : fiducials) {
    h.UpdateValue(f.x);
    h.UpdateValue(f.y);
  }
  h.Update(simulator_params);
  h.UpdateValue('\0');
  h.Update(sampler);
  h.UpdateValue('\0');
  h.Update(source);
  return h.value();
}

absl::Status DatasetHeader::SameJob(const DatasetHeader& o) const {
  auto differ = [](const char* field) {
    return absl::FailedPreconditionError(
        absl::StrFormat("the existing file is a different job: its %s differs", field));
  };
  if (layout != o.layout) return differ("layout");
  if (scenario != o.scenario) return differ("scenario");
  if (constrained_parity != o.constrained_parity) return differ("constrained parity");
  if (seed != o.seed) return differ("seed");
  if (runs != o.runs) return differ("run count");
  if (first_run != o.first_run) return differ("first run");
  if (bases.size() != o.bases.size()) return differ("robot count");
  for (size_t i = 0; i < bases.size(); ++i) {
    if (bases[i].x != o.bases[i].x || bases[i].y != o.bases[i].y) return differ("robot bases");
  }
  if (fiducials.size() != o.fiducials.size()) return differ("fiducials");
  for (size_t i = 0; i < fiducials.size(); ++i) {
    if (fiducials[i].x != o.fiducials[i].x || fiducials[i].y != o.fiducials[i].y)
      return differ("fiducials");
  }
  if (simulator_params != o.simulator_params) return differ("simulator parameters");
  if (sampler != o.sampler) return differ("sampler parameters");
  if (source != o.source) return differ("source");
  return absl::OkStatus();
}

// ----- DatasetWriter -----

struct DatasetWriter::Handles {
  H5Id file;
  H5Id targets, parity, converged, arrival, final_alpha, final_beta, steps, stop, collisions,
      progressing, checksum, done;
};

DatasetWriter::DatasetWriter() : h_(std::make_unique<Handles>()) {}
DatasetWriter::~DatasetWriter() { (void)Close(); }

absl::StatusOr<std::unique_ptr<DatasetWriter>> DatasetWriter::Create(const std::string& path,
                                                                     const DatasetHeader& header,
                                                                     bool overwrite) {
  SilenceHdf5();
  if (!overwrite && std::filesystem::exists(path)) {
    return absl::AlreadyExistsError(absl::StrFormat(
        "%s exists (use --resume to continue it, or --overwrite to replace it)", path));
  }
  if (header.runs < 1 || header.robots() < 1) {
    return absl::InvalidArgumentError("a dataset needs at least one run and one robot");
  }
  std::unique_ptr<DatasetWriter> w(new DatasetWriter());
  w->path_ = path;
  w->robots_ = header.robots();
  w->done_.assign(static_cast<size_t>(header.runs), false);
  w->outcome_hashes_.assign(static_cast<size_t>(header.runs), 0);
  H5Id fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  w->h_->file = H5Id(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
  if (!w->h_->file.valid()) {
    return absl::PermissionDeniedError(absl::StrFormat("%s: cannot create file", path));
  }
  const hid_t file = w->h_->file.get();
  ASTROCONV_RETURN_IF_ERROR(WriteHeader(file, header));
  H5Id runs(H5Gcreate2(file, "runs", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  const hsize_t n = static_cast<hsize_t>(header.runs);
  const hsize_t r = static_cast<hsize_t>(header.robots());
  struct Spec {
    const char* name;
    hid_t type;
    std::vector<hsize_t> dims;
    bool fill;
    H5Id* out;
  };
  Spec specs[] = {
      {"targets_mm", H5T_IEEE_F64LE, {n, r, 2}, false, &w->h_->targets},
      {"parity", H5T_STD_U8LE, {n, r}, false, &w->h_->parity},
      {"converged", H5T_STD_U8LE, {n, r}, false, &w->h_->converged},
      {"arrival_step", H5T_STD_I32LE, {n, r}, false, &w->h_->arrival},
      {"final_alpha_deg", H5T_IEEE_F32LE, {n, r}, false, &w->h_->final_alpha},
      {"final_beta_deg", H5T_IEEE_F32LE, {n, r}, false, &w->h_->final_beta},
      {"steps", H5T_STD_I32LE, {n}, true, &w->h_->steps},
      {"stop_reason", H5T_STD_U8LE, {n}, true, &w->h_->stop},
      {"collisions", H5T_STD_I32LE, {n}, true, &w->h_->collisions},
      {"progressing", H5T_STD_I32LE, {n}, true, &w->h_->progressing},
      {"checksum", H5T_STD_U64LE, {n}, true, &w->h_->checksum},
      {"done", H5T_STD_U8LE, {n}, true, &w->h_->done},
  };
  for (Spec& s : specs) {
    ASTROCONV_ASSIGN_OR_RETURN(auto ds, CreateArray(runs.get(), s.name, s.type, s.dims, s.fill));
    *s.out = std::move(ds);
  }
  ASTROCONV_RETURN_IF_ERROR(w->Flush());
  return w;
}

absl::StatusOr<std::unique_ptr<DatasetWriter>> DatasetWriter::OpenForResume(
    const std::string& path, const DatasetHeader& expected) {
  SilenceHdf5();
  ASTROCONV_ASSIGN_OR_RETURN(auto existing, Dataset::Load(path, /*allow_incomplete=*/true));
  if (auto s = existing.header().SameJob(expected); !s.ok()) {
    return absl::FailedPreconditionError(absl::StrFormat("%s: %s", path, s.message()));
  }
  std::unique_ptr<DatasetWriter> w(new DatasetWriter());
  w->path_ = path;
  w->robots_ = expected.robots();
  w->done_.assign(static_cast<size_t>(expected.runs), false);
  w->outcome_hashes_.assign(static_cast<size_t>(expected.runs), 0);
  for (int i = 0; i < expected.runs; ++i) {
    if (existing.done(i)) {
      w->done_[static_cast<size_t>(i)] = true;
      const RunRecord run = existing.Run(i);
      w->outcome_hashes_[static_cast<size_t>(i)] =
          RunOutcomeHash(run.targets, run.parity, run.converged);
    }
  }
  w->h_->file = H5Id(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
  if (!w->h_->file.valid())
    return absl::PermissionDeniedError(absl::StrFormat("%s: cannot open for writing", path));
  H5Id runs(H5Gopen2(w->h_->file.get(), "runs", H5P_DEFAULT), H5Gclose);
  struct Spec {
    const char* name;
    H5Id* out;
  };
  Spec specs[] = {{"targets_mm", &w->h_->targets},
                  {"parity", &w->h_->parity},
                  {"converged", &w->h_->converged},
                  {"arrival_step", &w->h_->arrival},
                  {"final_alpha_deg", &w->h_->final_alpha},
                  {"final_beta_deg", &w->h_->final_beta},
                  {"steps", &w->h_->steps},
                  {"stop_reason", &w->h_->stop},
                  {"collisions", &w->h_->collisions},
                  {"progressing", &w->h_->progressing},
                  {"checksum", &w->h_->checksum},
                  {"done", &w->h_->done}};
  for (Spec& s : specs) {
    *s.out = H5Id(H5Dopen2(runs.get(), s.name, H5P_DEFAULT), H5Dclose);
    if (!s.out->valid()) return Corrupt(path, absl::StrFormat("missing dataset '%s'", s.name));
  }
  // Runs that were not verified are rewritten; clear their flags first.
  for (int i = 0; i < expected.runs; ++i) {
    if (!w->done_[static_cast<size_t>(i)]) {
      const std::uint8_t zero = 0;
      ASTROCONV_RETURN_IF_ERROR(
          WriteRows(w->h_->done.get(), H5T_NATIVE_UINT8, static_cast<hsize_t>(i), 1, &zero));
    }
  }
  return w;
}

absl::Status DatasetWriter::Write(int index, const RunRecord& run) {
  if (!h_->file.valid()) return absl::FailedPreconditionError("dataset writer is closed");
  if (index < 0 || static_cast<size_t>(index) >= done_.size()) {
    return absl::OutOfRangeError(absl::StrFormat("run index %d out of range", index));
  }
  const size_t n = static_cast<size_t>(robots_);
  if (run.targets.size() != n || run.parity.size() != n || run.converged.size() != n ||
      run.arrival_step.size() != n || run.final_alpha_deg.size() != n ||
      run.final_beta_deg.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrFormat("run %d: per-robot arrays must have %d entries", index, robots_));
  }
  const hsize_t row = static_cast<hsize_t>(index);
  const std::uint64_t outcome = RunOutcomeHash(run.targets, run.parity, run.converged);
  const std::uint8_t stop = static_cast<std::uint8_t>(run.stop_reason);
  const std::uint64_t integrity =
      RunIntegrity(outcome, run.arrival_step.data(), run.final_alpha_deg.data(),
                   run.final_beta_deg.data(), n, run.steps, stop, run.collisions, run.progressing);
  const std::uint8_t one = 1;
  for (auto s :
       {WriteRows(h_->targets.get(), H5T_NATIVE_DOUBLE, row, 1, run.targets.data()),
        WriteRows(h_->parity.get(), H5T_NATIVE_UINT8, row, 1, run.parity.data()),
        WriteRows(h_->converged.get(), H5T_NATIVE_UINT8, row, 1, run.converged.data()),
        WriteRows(h_->arrival.get(), H5T_NATIVE_INT32, row, 1, run.arrival_step.data()),
        WriteRows(h_->final_alpha.get(), H5T_NATIVE_FLOAT, row, 1, run.final_alpha_deg.data()),
        WriteRows(h_->final_beta.get(), H5T_NATIVE_FLOAT, row, 1, run.final_beta_deg.data()),
        WriteRows(h_->steps.get(), H5T_NATIVE_INT32, row, 1, &run.steps),
        WriteRows(h_->stop.get(), H5T_NATIVE_UINT8, row, 1, &stop),
        WriteRows(h_->collisions.get(), H5T_NATIVE_INT32, row, 1, &run.collisions),
        WriteRows(h_->progressing.get(), H5T_NATIVE_INT32, row, 1, &run.progressing),
        WriteRows(h_->checksum.get(), H5T_NATIVE_UINT64, row, 1, &integrity)}) {
    if (!s.ok())
      return absl::InternalError(absl::StrFormat("%s: run %d: %s", path_, index, s.message()));
  }
  // The done flag last, after the run's data reached the library.
  ASTROCONV_RETURN_IF_ERROR(WriteRows(h_->done.get(), H5T_NATIVE_UINT8, row, 1, &one));
  done_[static_cast<size_t>(index)] = true;
  outcome_hashes_[static_cast<size_t>(index)] = outcome;
  return absl::OkStatus();
}

absl::Status DatasetWriter::Flush() {
  if (!h_->file.valid()) return absl::OkStatus();
  if (H5Fflush(h_->file.get(), H5F_SCOPE_GLOBAL) < 0) {
    return absl::InternalError(absl::StrFormat("%s: flush failed", path_));
  }
  return absl::OkStatus();
}

absl::Status DatasetWriter::Close() {
  if (!h_ || !h_->file.valid()) return absl::OkStatus();
  absl::Status s = Flush();
  *h_ = Handles();
  return s;
}

// ----- Dataset -----

absl::StatusOr<Dataset> Dataset::Load(const std::string& path, bool allow_incomplete) {
  SilenceHdf5();
  if (!std::filesystem::exists(path))
    return absl::NotFoundError(absl::StrFormat("%s: no such file", path));
  if (H5Fis_hdf5(path.c_str()) <= 0) return Corrupt(path, "not an HDF5 file");
  H5Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) return Corrupt(path, "cannot open as HDF5");
  ASTROCONV_ASSIGN_OR_RETURN(auto header, ReadHeader(file.get(), path));
  Dataset d;
  d.header_ = std::move(header);
  const hsize_t n = static_cast<hsize_t>(d.header_.runs);
  const hsize_t r = static_cast<hsize_t>(d.header_.robots());
  H5Id runs(H5Gopen2(file.get(), "runs", H5P_DEFAULT), H5Gclose);
  if (!runs.valid()) return Corrupt(path, "missing group 'runs'");
  std::vector<double> targets;
  for (auto s :
       {ReadArray(runs.get(), "targets_mm", H5T_NATIVE_DOUBLE, {n, r, 2}, targets, path),
        ReadArray(runs.get(), "parity", H5T_NATIVE_UINT8, {n, r}, d.parity_, path),
        ReadArray(runs.get(), "converged", H5T_NATIVE_UINT8, {n, r}, d.converged_, path),
        ReadArray(runs.get(), "arrival_step", H5T_NATIVE_INT32, {n, r}, d.arrival_, path),
        ReadArray(runs.get(), "final_alpha_deg", H5T_NATIVE_FLOAT, {n, r}, d.final_alpha_, path),
        ReadArray(runs.get(), "final_beta_deg", H5T_NATIVE_FLOAT, {n, r}, d.final_beta_, path),
        ReadArray(runs.get(), "steps", H5T_NATIVE_INT32, {n}, d.steps_, path),
        ReadArray(runs.get(), "stop_reason", H5T_NATIVE_UINT8, {n}, d.stop_, path),
        ReadArray(runs.get(), "collisions", H5T_NATIVE_INT32, {n}, d.collisions_, path),
        ReadArray(runs.get(), "progressing", H5T_NATIVE_INT32, {n}, d.progressing_, path),
        ReadArray(runs.get(), "done", H5T_NATIVE_UINT8, {n}, d.done_, path)}) {
    if (!s.ok()) return s;
  }
  std::vector<std::uint64_t> checksums;
  ASTROCONV_RETURN_IF_ERROR(
      ReadArray(runs.get(), "checksum", H5T_NATIVE_UINT64, {n}, checksums, path));
  d.targets_.resize(static_cast<size_t>(n * r));
  if (!targets.empty())
    std::memcpy(static_cast<void*>(d.targets_.data()), targets.data(),
                targets.size() * sizeof(double));
  d.outcome_hash_.assign(static_cast<size_t>(n), 0);
  const size_t rs = static_cast<size_t>(r);
  int complete = 0;
  for (size_t i = 0; i < static_cast<size_t>(n); ++i) {
    if (d.done_[i] > 1) return Corrupt(path, absl::StrFormat("run %d: bad done flag", i));
    if (d.done_[i] == 0) continue;
    const size_t o = i * rs;
    const std::uint64_t outcome =
        OutcomeHashRaw(&d.targets_[o], &d.parity_[o], &d.converged_[o], rs);
    const std::uint64_t integrity =
        RunIntegrity(outcome, &d.arrival_[o], &d.final_alpha_[o], &d.final_beta_[o], rs,
                     d.steps_[i], d.stop_[i], d.collisions_[i], d.progressing_[i]);
    if (integrity != checksums[i]) {
      if (allow_incomplete) {
        d.done_[i] = 0;  // a run torn by a crash: to be redone
        continue;
      }
      return Corrupt(path, absl::StrFormat("run %d: checksum mismatch", i));
    }
    for (size_t k = 0; k < rs; ++k) {
      if (d.parity_[o + k] > 1 || d.converged_[o + k] > 1) {
        return Corrupt(path, absl::StrFormat("run %d robot %d: flag is not 0 or 1", i, k));
      }
    }
    d.outcome_hash_[i] = outcome;
    ++complete;
  }
  if (!allow_incomplete && complete != d.header_.runs) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "%s: incomplete dataset, %d of %d runs done (finish it with astroconv simulate --resume)",
        path, complete, d.header_.runs));
  }
  return d;
}

absl::StatusOr<Dataset> Dataset::FromRuns(DatasetHeader header, std::vector<RunRecord> runs) {
  const size_t r = static_cast<size_t>(header.robots());
  header.runs = static_cast<int>(runs.size());
  Dataset d;
  d.header_ = std::move(header);
  for (size_t i = 0; i < runs.size(); ++i) {
    RunRecord& run = runs[i];
    if (run.targets.size() != r || run.parity.size() != r || run.converged.size() != r) {
      return absl::InvalidArgumentError(
          absl::StrFormat("run %d: per-robot arrays must have %d entries", i, r));
    }
    if (run.arrival_step.empty()) run.arrival_step.assign(r, -1);
    if (run.final_alpha_deg.empty())
      run.final_alpha_deg.assign(r, std::numeric_limits<float>::quiet_NaN());
    if (run.final_beta_deg.empty())
      run.final_beta_deg.assign(r, std::numeric_limits<float>::quiet_NaN());
    d.targets_.insert(d.targets_.end(), run.targets.begin(), run.targets.end());
    for (Parity p : run.parity) d.parity_.push_back(static_cast<std::uint8_t>(p));
    d.converged_.insert(d.converged_.end(), run.converged.begin(), run.converged.end());
    d.arrival_.insert(d.arrival_.end(), run.arrival_step.begin(), run.arrival_step.end());
    d.final_alpha_.insert(d.final_alpha_.end(), run.final_alpha_deg.begin(),
                          run.final_alpha_deg.end());
    d.final_beta_.insert(d.final_beta_.end(), run.final_beta_deg.begin(), run.final_beta_deg.end());
    d.steps_.push_back(run.steps);
    d.stop_.push_back(static_cast<std::uint8_t>(run.stop_reason));
    d.collisions_.push_back(run.collisions);
    d.progressing_.push_back(run.progressing);
    d.done_.push_back(1);
    d.outcome_hash_.push_back(RunOutcomeHash(run.targets, run.parity, run.converged));
  }
  return d;
}

absl::Status Dataset::Save(const std::string& path, bool overwrite) const {
  ASTROCONV_ASSIGN_OR_RETURN(auto writer, DatasetWriter::Create(path, header_, overwrite));
  for (int i = 0; i < runs(); ++i) {
    if (!done(i)) continue;
    ASTROCONV_RETURN_IF_ERROR(writer->Write(i, Run(i)));
  }
  return writer->Close();
}

int Dataset::completed_runs() const {
  int n = 0;
  for (std::uint8_t d : done_) n += d;
  return n;
}

std::vector<int> Dataset::CompleteRuns(int limit) const {
  const int end = limit < 0 ? runs() : std::min(limit, runs());
  std::vector<int> complete;
  for (int r = 0; r < end; ++r)
    if (done(r)) complete.push_back(r);
  return complete;
}

const RunRecord Dataset::Run(int run) const {
  RunRecord r;
  const size_t n = static_cast<size_t>(robots());
  const size_t o = static_cast<size_t>(run) * n;
  r.targets.assign(targets_.begin() + static_cast<std::ptrdiff_t>(o),
                   targets_.begin() + static_cast<std::ptrdiff_t>(o + n));
  for (size_t k = 0; k < n; ++k) r.parity.push_back(static_cast<Parity>(parity_[o + k]));
  r.converged.assign(converged_.begin() + static_cast<std::ptrdiff_t>(o),
                     converged_.begin() + static_cast<std::ptrdiff_t>(o + n));
  r.arrival_step.assign(arrival_.begin() + static_cast<std::ptrdiff_t>(o),
                        arrival_.begin() + static_cast<std::ptrdiff_t>(o + n));
  r.final_alpha_deg.assign(final_alpha_.begin() + static_cast<std::ptrdiff_t>(o),
                           final_alpha_.begin() + static_cast<std::ptrdiff_t>(o + n));
  r.final_beta_deg.assign(final_beta_.begin() + static_cast<std::ptrdiff_t>(o),
                          final_beta_.begin() + static_cast<std::ptrdiff_t>(o + n));
  r.steps = steps_[static_cast<size_t>(run)];
  r.stop_reason = static_cast<StopReason>(stop_[static_cast<size_t>(run)]);
  r.collisions = collisions_[static_cast<size_t>(run)];
  r.progressing = progressing_[static_cast<size_t>(run)];
  return r;
}

double Dataset::MeanConvergence() const {
  double sum = 0.0;
  int runs_done = 0;
  const size_t n = static_cast<size_t>(robots());
  for (size_t i = 0; i < done_.size(); ++i) {
    if (!done_[i]) continue;
    int c = 0;
    for (size_t k = 0; k < n; ++k) c += converged_[i * n + k];
    sum += static_cast<double>(c) / static_cast<double>(n);
    ++runs_done;
  }
  return runs_done ? sum / runs_done : 0.0;
}

std::string Dataset::OutcomeChecksum() const {
  std::vector<std::uint64_t> hashes;
  for (size_t i = 0; i < done_.size(); ++i) {
    if (done_[i]) hashes.push_back(outcome_hash_[i]);
  }
  return astroconv::OutcomeChecksum(hashes);
}

}  // namespace astroconv
