# libFuzzer targets for the YAML loaders and the message validators: one executable per
# tests/fuzz/fuzz_*.cpp, seed corpus in tests/fuzz/corpus/<target>/ (see docs/fuzzing.md).
#
# libFuzzer needs clang while the project builds with g++, so the targets live in a separate
# clang build tree that tools/fuzz.sh configures with TANDEM_BUILD_FUZZERS=ON. In the ordinary
# build this directory only registers the CTest tests (label fuzz) that drive tools/fuzz.sh.
option(TANDEM_BUILD_FUZZERS "Build the libFuzzer targets (clang only; see tools/fuzz.sh)" OFF)

file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)

if(TANDEM_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TANDEM_BUILD_FUZZERS needs clang (-fsanitize=fuzzer); configure with "
                        "-DCMAKE_CXX_COMPILER=clang++-14 or use tools/fuzz.sh")
  endif()
  # No recovery: a UBSan finding must stop the run like a crash, or the fuzzer just prints it.
  set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  # The code under test gets coverage instrumentation without libFuzzer's main().
  # yaml-cpp is the system's shared library and stays uninstrumented.
  target_compile_options(tandem_config PRIVATE -fsanitize=fuzzer-no-link ${sanitizers})
  foreach(src ${fuzz_sources})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${sanitizers})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer ${sanitizers})
    # validate.hpp is header-only: its include directory, not tandem_runtime (which would pull
    # in the bus, spdlog and the chain).
    target_include_directories(${name} PRIVATE ${TANDEM_SOURCE_DIR}/common/runtime/include)
    target_link_libraries(${name} PRIVATE tandem_config tandem_msgs)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  endforeach()
  add_custom_target(tandem_fuzzers)
  foreach(src ${fuzz_sources})
    get_filename_component(name ${src} NAME_WE)
    add_dependencies(tandem_fuzzers ${name})
  endforeach()
else()
  # One clang tree for all targets, built once by the setup test; the targets run one at a
  # time so that each fuzzer has both cores' worth of machine and the timings stay honest.
  set(fuzz_build_dir ${CMAKE_BINARY_DIR}/fuzz-build)
  set(fuzz_script ${TANDEM_SOURCE_DIR}/tools/fuzz.sh)
  add_test(NAME fuzz_build
           COMMAND ${fuzz_script} --build-only --build-dir ${fuzz_build_dir} --jobs 2)
  set_tests_properties(fuzz_build PROPERTIES LABELS fuzz TIMEOUT 300 RUN_SERIAL TRUE
                       FIXTURES_SETUP fuzz_tree)
  foreach(src ${fuzz_sources})
    get_filename_component(name ${src} NAME_WE)
    add_test(NAME ${name}
             COMMAND ${fuzz_script} --target ${name} --seconds 15 --build-dir ${fuzz_build_dir}
                     --no-build)
    set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 120 RUN_SERIAL TRUE
                         FIXTURES_REQUIRED fuzz_tree)
  endforeach()
endif()
