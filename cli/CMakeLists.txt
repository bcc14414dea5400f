# The astroconv program: the offline jobs (layout, simulate, dataset, train, evaluate, tune, ...).
add_library(astroconv_cli STATIC
  bundle_command.cc
  common.cc
  dataset_command.cc
  evaluate_command.cc
  layout_command.cc
  progress.cc
  render_command.cc
  report.cc
  simulate_command.cc
  train_command.cc
  tune_command.cc
  field_command.cc
  assign_command.cc
  optimize_command.cc
  planner_bench_command.cc pool_command.cc
)
target_link_libraries(astroconv_cli PUBLIC astroconv::core absl::strings absl::str_format Threads::Threads PRIVATE astroconv_warnings)

add_executable(astroconv main.cc)
target_link_libraries(astroconv PRIVATE astroconv_cli astroconv_warnings)
