# libFuzzer targets, one per parser (docs/fuzzing.md). Built only by the `fuzz` preset (clang,
# THERMOFORM_FUZZ=ON): the whole project is compiled with -fsanitize=fuzzer-no-link,address,undefined
# and only the components the parsers live in are built. sim is too big for that (CGAL, the
# solver), so the parser sources of sim and daemon are compiled here into small libraries: the same
# code production runs, without the rest.
set(THERMOFORM_FUZZ_LINK_FLAGS -fsanitize=fuzzer,address,undefined)

add_library(thermoform_fuzz_sim_parsers STATIC
  ${PROJECT_SOURCE_DIR}/sim/src/mesh/model_files.cpp
  ${PROJECT_SOURCE_DIR}/sim/src/mesh/gltf_model_file.cpp
  ${PROJECT_SOURCE_DIR}/sim/src/mesh/threemf_model_file.cpp
  ${PROJECT_SOURCE_DIR}/sim/src/mesh/mesh_repair.cpp
  ${PROJECT_SOURCE_DIR}/sim/src/mesh/model_file_checks.cpp
  ${PROJECT_SOURCE_DIR}/sim/src/pattern/texture.cpp
  ${PROJECT_SOURCE_DIR}/sim/src/profiles/profile_loader.cpp
  ${PROJECT_SOURCE_DIR}/sim/src/calibration/calibration.cpp)
target_include_directories(thermoform_fuzz_sim_parsers
  PUBLIC ${PROJECT_SOURCE_DIR}/sim/include ${PROJECT_SOURCE_DIR}/sim/src)
target_compile_definitions(thermoform_fuzz_sim_parsers PRIVATE
  THERMOFORM_VERSION="${PROJECT_VERSION}"
  THERMOFORM_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  THERMOFORM_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/thermoform/config")
target_link_libraries(thermoform_fuzz_sim_parsers
  PUBLIC thermoform::base Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE thermoform::warnings OpenMeshCore fmt::fmt PNG::PNG JPEG::JPEG TinyGLTF::TinyGLTF
          ${LIB3MF_LIBRARY})
set_source_files_properties(${PROJECT_SOURCE_DIR}/sim/src/mesh/threemf_model_file.cpp
  PROPERTIES COMPILE_OPTIONS "-isystem;${LIB3MF_INCLUDE_DIR}")

add_library(thermoform_fuzz_daemon_config STATIC ${PROJECT_SOURCE_DIR}/daemon/src/config.cpp)
target_include_directories(thermoform_fuzz_daemon_config PUBLIC ${PROJECT_SOURCE_DIR}/daemon/include)
target_link_libraries(thermoform_fuzz_daemon_config
  PUBLIC thermoform::base thermoform::protocol thermoform::drivers thermoform::asio
         nlohmann_json::nlohmann_json
  PRIVATE thermoform::warnings fmt::fmt)

# The short run each target gets in the test suite; tools/fuzz runs them for longer.
set(THERMOFORM_FUZZ_TEST_SECONDS 20 CACHE STRING "Seconds each fuzz target runs in the test suite")

# thermoform_add_fuzzer(NAME SOURCE FILE LIBS ... [DICT file] [CORPUS dir] [DEFINES ...])
function(thermoform_add_fuzzer name)
  cmake_parse_arguments(ARG "" "SOURCE;DICT;CORPUS" "LIBS;DEFINES" ${ARGN})
  add_executable(${name} ${ARG_SOURCE})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} thermoform::warnings)
  target_compile_definitions(${name} PRIVATE THERMOFORM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ${ARG_DEFINES})
  target_link_options(${name} PRIVATE ${THERMOFORM_FUZZ_LINK_FLAGS})
  set(dict "")
  if(ARG_DICT)
    set(dict ${CMAKE_CURRENT_SOURCE_DIR}/dict/${ARG_DICT})
  endif()
  add_test(NAME Fuzz.${name}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-fuzzer $<TARGET_FILE:${name}> ${THERMOFORM_FUZZ_TEST_SECONDS}
            ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${ARG_CORPUS} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}
            ${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name} "${dict}")
  math(EXPR timeout "${THERMOFORM_FUZZ_TEST_SECONDS} + 120")
  set_tests_properties(Fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT ${timeout})
endfunction()

thermoform_add_fuzzer(fuzz_rpc SOURCE fuzz_rpc.cpp LIBS thermoform::protocol DICT json.dict CORPUS rpc)
thermoform_add_fuzzer(fuzz_job_file SOURCE fuzz_job_file.cpp LIBS thermoform::protocol DICT json.dict
  CORPUS job_file)
thermoform_add_fuzzer(fuzz_daemon_config SOURCE fuzz_daemon_config.cpp LIBS thermoform_fuzz_daemon_config
  DICT json.dict CORPUS daemon_config)
thermoform_add_fuzzer(fuzz_device_config SOURCE fuzz_device_config.cpp LIBS thermoform::drivers
  DICT json.dict CORPUS device_config)
thermoform_add_fuzzer(fuzz_profiles SOURCE fuzz_profiles.cpp LIBS thermoform_fuzz_sim_parsers DICT json.dict
  CORPUS profiles)
thermoform_add_fuzzer(fuzz_measurements SOURCE fuzz_measurements.cpp LIBS thermoform_fuzz_sim_parsers
  DICT json.dict CORPUS measurements)
foreach(format stl obj ply off)
  thermoform_add_fuzzer(fuzz_mesh_${format} SOURCE fuzz_mesh.cpp LIBS thermoform_fuzz_sim_parsers
    DICT ${format}.dict CORPUS mesh_${format} DEFINES THERMOFORM_FUZZ_MESH_EXTENSION=".${format}")
endforeach()
# glTF's binary container: a JSON chunk (hence the JSON dictionary) and a binary chunk.
thermoform_add_fuzzer(fuzz_mesh_gltf SOURCE fuzz_mesh.cpp LIBS thermoform_fuzz_sim_parsers
  DICT json.dict CORPUS mesh_glb DEFINES THERMOFORM_FUZZ_MESH_EXTENSION=".glb")
thermoform_add_fuzzer(fuzz_texture SOURCE fuzz_texture.cpp LIBS thermoform_fuzz_sim_parsers CORPUS texture)
thermoform_add_fuzzer(fuzz_modbus_replies SOURCE fuzz_modbus_replies.cpp LIBS thermoform::drivers
  CORPUS modbus_replies)
target_include_directories(fuzz_modbus_replies PRIVATE ${PROJECT_SOURCE_DIR}/drivers/src)
