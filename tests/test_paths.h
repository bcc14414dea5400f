// Where the tests find files outside the build: the SDSS-V wok tables in ../shared (never
// copied into the project) and the programs just built.
#ifndef ASTROCONV_TESTS_TEST_PATHS_H_
#define ASTROCONV_TESTS_TEST_PATHS_H_

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "gtest/gtest.h"

namespace astroconv::testing {

// ASTROCONV_WOK_DIR if set, else <source>/../shared/data/sdss-v-wok; empty when absent.
inline std::string WokDir() {
  if (const char* env = std::getenv("ASTROCONV_WOK_DIR")) return env;
  const std::string dir = std::string(ASTROCONV_SOURCE_DIR) + "/../shared/data/sdss-v-wok";
  return std::filesystem::exists(dir + "/positionerTable.csv") ? dir : "";
}

// A fresh temporary directory for one test.
inline std::string TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("astroconv-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

// Writes `text` to a file `name` in gtest's temporary directory and returns its path.
inline std::string WriteTempFile(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace astroconv::testing

#endif  // ASTROCONV_TESTS_TEST_PATHS_H_
