// libFuzzer target: the bundle loader (core/model/model_bundle.h) on arbitrary bytes. The checksum
// trailer is recomputed over the input first, so that the fuzzer reaches the parser behind it
// (otherwise almost every input stops at "checksum mismatch"). A bundle that loads must also
// build the fast evaluator and evaluate an assignment without crashing. Built by scripts/fuzz.sh.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "core/base/checksum.h"
#include "core/eval/fast_evaluator.h"
#include "core/model/model_bundle.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path =
      "/tmp/astroconv-bundle-fuzz-" + std::to_string(getpid()) + ".bundle";
  std::vector<std::uint8_t> bytes(data, data + size);
  if (bytes.size() >= 16) {
    astroconv::Fnv1a64 h;
    h.Update(bytes.data(), bytes.size() - 8);
    const std::uint64_t sum = h.value();
    std::memcpy(bytes.data() + bytes.size() - 8, &sum, 8);
  }
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  }
  auto bundle = astroconv::ModelBundle::Load(path);
  if (!bundle.ok()) return 0;
  if (bundle->robots() > 4096 || bundle->stored_runs() > 4096) return 0;
  auto shared = std::make_shared<const astroconv::ModelBundle>(*std::move(bundle));
  auto evaluator = astroconv::FastEvaluator::Create(shared);
  if (!evaluator.ok()) return 0;
  std::vector<astroconv::Vec2> targets(shared->bases());
  for (auto& t : targets) t.x += 10.0;
  std::vector<astroconv::Parity> parity(targets.size(), astroconv::Parity::kClockwise);
  std::vector<double> out(targets.size());
  auto ws = (*evaluator)->NewWorkspace(1);
  (*evaluator)->Evaluate(targets.data(), parity.data(), 1, *ws, out.data());
  return 0;
}
