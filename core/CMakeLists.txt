add_library(astroconv_core
  assignment_file.cc
  calibration.cc
  checksum.cc
  cross_validation.cc
  dataset.cc
  fast_evaluator.cc
  internal/evaluator_avx512.cc
  features.cc
  field.cc
  focal_plane.cc
  geometry.cc
  hyperparameters.cc
  image.cc
  json_writer.cc
  knn.cc
  libsvm_export.cc
  metrics.cc
  model_bundle.cc
  pca.cc
  internal/csv.cc
  render.cc
  robot.cc
  simulator.cc
  svm.cc
  trainer.cc
  target_sampler.cc
)
add_library(astroconv::core ALIAS astroconv_core)
target_include_directories(astroconv_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(astroconv_core
  PUBLIC absl::status absl::statusor absl::strings absl::str_format
  PRIVATE astroconv_warnings ${HDF5_C_LIBRARIES} ZLIB::ZLIB svm Eigen3::Eigen)
target_include_directories(astroconv_core SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(astroconv_core PRIVATE ${HDF5_C_DEFINITIONS})
# Only the serving evaluator is built for AVX2/FMA (x86-64-v3: every x86 server since ~2015):
# elsewhere FMA contraction would change the simulator's floating-point results and checksums.
# Its AVX-512 inner loop is built for x86-64-v4 and used only where the CPU has AVX-512F.
if(ASTROCONV_EVALUATOR_ARCH)
  set_source_files_properties(fast_evaluator.cc PROPERTIES COMPILE_OPTIONS "-march=${ASTROCONV_EVALUATOR_ARCH};-O3;-ffp-contract=fast;-Wno-psabi")
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    set_source_files_properties(internal/evaluator_avx512.cc PROPERTIES COMPILE_OPTIONS "-march=x86-64-v4;-O3;-ffp-contract=fast;-Wno-psabi;-Wno-maybe-uninitialized;-Wno-uninitialized")
  endif()
endif()

if(ASTROCONV_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(simulator_benchmark simulator_benchmark.cc)
  target_link_libraries(simulator_benchmark PRIVATE astroconv::core benchmark::benchmark astroconv_warnings)
  add_executable(evaluator_benchmark evaluator_benchmark.cc)
  target_link_libraries(evaluator_benchmark PRIVATE astroconv::core benchmark::benchmark svm astroconv_warnings)
endif()
