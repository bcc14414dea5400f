# The core, one library per layer; each layer uses only the layers it names:
#
#   base                     utilities
#   plane  -> base           the focal plane, kinematics, collisions, assignments
#   sim    -> plane          the coordination simulator
#   data   -> sim            the dataset file (HDF5)
#   model  -> plane          what a trained predictor is (features, SVM, bundle)
#   eval   -> model          the serving evaluator
#   learn  -> data, eval     training (libsvm), validation, tuning, held-out scores of bundles
#   plan   -> plane, eval    fields, the baseline planner (CBC), the optimizer
#   proof  -> plan, sim      planner-bench: the planner loop's assignments, simulated
#
# The server links base, plane, model, eval and plan only: no HDF5, no libsvm, no simulator.
function(astroconv_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(astroconv_${name} STATIC ${L_SOURCES})
  add_library(astroconv::${name} ALIAS astroconv_${name})
  target_include_directories(astroconv_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(astroconv_${name} PUBLIC ${L_PUBLIC} PRIVATE astroconv_warnings ${L_PRIVATE})
endfunction()

# Utilities: checks, checksums, random numbers, JSON, CSV, flags, time.
astroconv_layer(base
  SOURCES base/checksum.cc base/csv.cc base/flags.cc base/json_writer.cc
  PUBLIC absl::status absl::statusor absl::strings absl::str_format)

# The focal plane: geometry, robot kinematics, collisions, the pose grid, layouts, assignments.
astroconv_layer(plane
  SOURCES plane/assignment.cc plane/focal_plane.cc plane/geometry.cc plane/robot.cc
  PUBLIC astroconv::base)

# The coordination planner's simulation: random assignments, the simulator, run records, drawing
# (SVG, and PNG through zlib).
astroconv_layer(sim
  SOURCES sim/image.cc sim/job.cc sim/render.cc sim/run_record.cc sim/scene.cc sim/simulator.cc sim/target_sampler.cc
  PUBLIC astroconv::plane
  PRIVATE ZLIB::ZLIB)

# The labelled dataset file (HDF5).
astroconv_layer(data
  SOURCES data/dataset.cc
  PUBLIC astroconv::sim
  PRIVATE ${HDF5_C_LIBRARIES})
target_include_directories(astroconv_data SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(astroconv_data PRIVATE ${HDF5_C_DEFINITIONS})

# What a trained predictor is: features, SVM, calibration, hyperparameters, the bundle format.
astroconv_layer(model
  SOURCES model/calibration.cc model/features.cc model/hyperparameters.cc model/libsvm_export.cc
          model/mlp.cc model/mlp_avx2.cc model/mlp_avx512.cc model/model_bundle.cc model/pooled_rows.cc
          model/svm.cc
  PUBLIC astroconv::plane)
# The MLP forward pass's loops (core/model/internal/mlp_kernels.h): one file per instruction set,
# chosen at run time, products and sums never fused (-ffp-contract=off), so that every one gives
# the portable loop's bits.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(model/mlp_avx2.cc PROPERTIES COMPILE_OPTIONS "-march=x86-64-v3;-O3;-ffp-contract=off;-Wno-psabi")
  set_source_files_properties(model/mlp_avx512.cc PROPERTIES COMPILE_OPTIONS "-march=x86-64-v4;-O3;-ffp-contract=off;-Wno-psabi;-Wno-maybe-uninitialized;-Wno-uninitialized")
endif()
set_source_files_properties(model/mlp.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

# The serving evaluator.
astroconv_layer(eval
  SOURCES eval/fast_evaluator.cc eval/internal/evaluator.cc eval/internal/kernels_portable.cc
          eval/internal/kernels_avx2.cc eval/internal/kernels_avx512.cc
  PUBLIC astroconv::model)
# Only the evaluator's vector loops are built for their instruction sets, one file each, and
# chosen at run time where the CPU has them (FastEvaluator::Create); everything else, the
# evaluator's set-up included, is built for the compiler's baseline, so that one binary runs on
# any x86-64 CPU (and FMA contraction does not change the simulator's results and checksums).
# AVX2 + FMA: x86-64-v3, every x86 server since ~2015; AVX-512F: x86-64-v4.
if(ASTROCONV_EVALUATOR_ARCH)
  set_source_files_properties(eval/internal/kernels_avx2.cc PROPERTIES COMPILE_OPTIONS "-march=${ASTROCONV_EVALUATOR_ARCH};-O3;-ffp-contract=fast;-Wno-psabi")
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    set_source_files_properties(eval/internal/kernels_avx512.cc PROPERTIES COMPILE_OPTIONS "-march=x86-64-v4;-O3;-ffp-contract=fast;-Wno-psabi;-Wno-maybe-uninitialized;-Wno-uninitialized")
  endif()
endif()

# Learning from a dataset: training (libsvm), k-NN, metrics, cross-validation, PCA, bundles.
astroconv_layer(learn
  SOURCES learn/bundle_builder.cc learn/bundle_score.cc learn/cross_validation.cc learn/evaluation.cc learn/knn.cc
          learn/metrics.cc learn/mlp.cc learn/pca.cc learn/pooled_teacher.cc learn/rbf_ridge.cc learn/tuning.cc learn/svm_training.cc learn/trainer.cc
  PUBLIC astroconv::data astroconv::model astroconv::eval
  PRIVATE svm Eigen3::Eigen)

# The planner loop: fields of targets, given assignments, the static rules, the baseline planner
# (COIN-OR CBC) and the optimizer (through the serving evaluator). No simulator: the server
# links it.
astroconv_layer(plan
  SOURCES plan/assignment_file.cc plan/baseline_planner.cc plan/field.cc plan/optimizer.cc
          plan/plan_geometry.cc
  PUBLIC astroconv::plane astroconv::eval
  PRIVATE PkgConfig::CBC)

# The proof by simulation (planner-bench): the planner loop's assignments, simulated.
astroconv_layer(proof
  SOURCES proof/planner_bench.cc
  PUBLIC astroconv::plan astroconv::sim)

# Everything, for the astroconv program and the tests.
add_library(astroconv_core INTERFACE)
add_library(astroconv::core ALIAS astroconv_core)
target_link_libraries(astroconv_core INTERFACE astroconv::learn astroconv::eval astroconv::plan astroconv::proof)
