cmake_minimum_required(VERSION 3.25)
project(astroconv VERSION 0.1.0 LANGUAGES C CXX)

option(ASTROCONV_WERROR "Treat compiler warnings as errors" OFF)
option(ASTROCONV_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ASTROCONV_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

find_package(Threads REQUIRED)
find_package(absl REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)

# Warnings for the project's own targets only.
add_library(astroconv_warnings INTERFACE)
target_compile_options(astroconv_warnings INTERFACE -Wall -Wextra -Wshadow -Wconversion)
if(ASTROCONV_WERROR)
  target_compile_options(astroconv_warnings INTERFACE -Werror)
endif()

add_subdirectory(core)
add_subdirectory(offline)

if(ASTROCONV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
