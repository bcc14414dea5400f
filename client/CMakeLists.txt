# The prediction map's description (client/map_style.txt), built into the program; the Python
# package copies the same file (client/python/setup.py).
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/map_style.txt ASTROCONV_MAP_STYLE)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS map_style.txt map_style.h.in)
configure_file(map_style.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/client/map_style_text.h @ONLY)

add_library(astroconv_client STATIC client_lib.cc prediction_map.cc)
target_include_directories(astroconv_client PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(astroconv_client PUBLIC astroconv::sim astroconv_proto gRPC::grpc++ absl::strings absl::str_format
                      PRIVATE astroconv_warnings)

add_executable(astroconv-client main.cc)
target_link_libraries(astroconv-client PRIVATE astroconv_client astroconv_warnings)
