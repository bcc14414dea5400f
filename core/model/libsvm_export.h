// Writes one robot's model of a bundle in libsvm's own model-file format, so that libsvm's
// tools (svm-predict from Debian's libsvm-tools) and library can check it. The support vectors
// are written as the scaled features the model sees; queries must be scaled the same way.
#ifndef ASTROCONV_CORE_MODEL_LIBSVM_EXPORT_H_
#define ASTROCONV_CORE_MODEL_LIBSVM_EXPORT_H_

#include <string>

#include "absl/status/status.h"
#include "core/model/model_bundle.h"

namespace astroconv {

// The model file's text. Labels are 1 (converged) and -1; libsvm's decision value equals the
// bundle's for the same scaled query.
std::string LibsvmModelText(const ModelBundle& bundle, int robot);
absl::Status WriteLibsvmModel(const ModelBundle& bundle, int robot, const std::string& path);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_LIBSVM_EXPORT_H_
