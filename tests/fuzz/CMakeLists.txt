# libFuzzer targets (scripts/fuzz.sh builds and runs them for a bounded time).
add_executable(validation_fuzzer validation_fuzzer.cc ${PROJECT_SOURCE_DIR}/server/validation.cc)
target_link_libraries(validation_fuzzer PRIVATE astroconv::eval astroconv::plan astroconv_proto)
target_link_options(validation_fuzzer PRIVATE -fsanitize=fuzzer)

add_executable(bundle_fuzzer bundle_fuzzer.cc)
target_link_libraries(bundle_fuzzer PRIVATE astroconv::eval)
target_link_options(bundle_fuzzer PRIVATE -fsanitize=fuzzer)
