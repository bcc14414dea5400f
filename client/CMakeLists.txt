add_library(astroconv_client STATIC client_lib.cc)
target_link_libraries(astroconv_client PUBLIC astroconv::sim astroconv_proto gRPC::grpc++ absl::strings absl::str_format
                      PRIVATE astroconv_warnings)

add_executable(astroconv-client main.cc)
target_link_libraries(astroconv-client PRIVATE astroconv_client astroconv_warnings)
