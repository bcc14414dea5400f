# C++ messages and gRPC stubs generated from astroconv/v1/*.proto (library astroconv_proto), and
# the Python ones for client/python (target astroconv_python_stubs, into build/python).
set(ASTROCONV_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/astroconv/v1/convergence.proto
                     ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto)
set(GEN ${CMAKE_CURRENT_BINARY_DIR})
get_target_property(ASTROCONV_GRPC_CPP_PLUGIN gRPC::grpc_cpp_plugin LOCATION)
add_custom_command(
  OUTPUT ${GEN}/astroconv/v1/convergence.pb.cc ${GEN}/astroconv/v1/convergence.pb.h
         ${GEN}/astroconv/v1/convergence.grpc.pb.cc ${GEN}/astroconv/v1/convergence.grpc.pb.h
         ${GEN}/grpc/health/v1/health.pb.cc ${GEN}/grpc/health/v1/health.grpc.pb.cc
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} -I ${CMAKE_CURRENT_SOURCE_DIR}
          --cpp_out=${GEN} --grpc_out=${GEN} --plugin=protoc-gen-grpc=${ASTROCONV_GRPC_CPP_PLUGIN}
          ${ASTROCONV_PROTOS}
  DEPENDS ${ASTROCONV_PROTOS}
  COMMENT "protoc: astroconv/v1 (C++)")
add_library(astroconv_proto STATIC
  ${GEN}/astroconv/v1/convergence.pb.cc ${GEN}/astroconv/v1/convergence.grpc.pb.cc
  ${GEN}/grpc/health/v1/health.pb.cc ${GEN}/grpc/health/v1/health.grpc.pb.cc)
target_include_directories(astroconv_proto SYSTEM PUBLIC ${GEN})
target_link_libraries(astroconv_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)

find_program(GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(GRPC_PYTHON_PLUGIN)
  set(PY ${PROJECT_BINARY_DIR}/python)
  add_custom_command(
    OUTPUT ${PY}/astroconv/v1/convergence_pb2.py ${PY}/astroconv/v1/convergence_pb2_grpc.py
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PY}
    COMMAND ${Protobuf_PROTOC_EXECUTABLE} -I ${CMAKE_CURRENT_SOURCE_DIR}
            --python_out=${PY} --grpc_python_out=${PY} --plugin=protoc-gen-grpc_python=${GRPC_PYTHON_PLUGIN}
            ${CMAKE_CURRENT_SOURCE_DIR}/astroconv/v1/convergence.proto
    COMMAND ${CMAKE_COMMAND} -E touch ${PY}/astroconv/__init__.py ${PY}/astroconv/v1/__init__.py
    # The reflection subset, for the tests, as top-level modules (a grpc/ package here would hide
    # Python's own grpc).
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PY}/testing
    COMMAND ${Protobuf_PROTOC_EXECUTABLE} -I ${CMAKE_CURRENT_SOURCE_DIR}/grpc/reflection/v1alpha
            --python_out=${PY}/testing --grpc_python_out=${PY}/testing --plugin=protoc-gen-grpc_python=${GRPC_PYTHON_PLUGIN}
            ${CMAKE_CURRENT_SOURCE_DIR}/grpc/reflection/v1alpha/reflection.proto
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/astroconv/v1/convergence.proto
            ${CMAKE_CURRENT_SOURCE_DIR}/grpc/reflection/v1alpha/reflection.proto
    COMMENT "protoc: astroconv/v1 (Python; Python's own grpc package has the health stubs' name)")
  add_custom_target(astroconv_python_stubs ALL
    DEPENDS ${PY}/astroconv/v1/convergence_pb2.py ${PY}/astroconv/v1/convergence_pb2_grpc.py)
endif()
