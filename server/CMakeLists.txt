add_library(astroconv_server STATIC
  model_store.cc
  observability.cc
  server.cc
  service.cc
  validation.cc
)
target_link_libraries(astroconv_server
  PUBLIC astroconv::eval astroconv::plan astroconv_proto gRPC::grpc++ gRPC::grpc++_reflection
         prometheus-cpp::core prometheus-cpp::pull spdlog::spdlog absl::str_format
  PRIVATE astroconv_warnings)

add_executable(astroconv-server main.cc)
target_link_libraries(astroconv-server PRIVATE astroconv_server astroconv_warnings)
