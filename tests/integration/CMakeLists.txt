# Integration tests: real DDS, real processes, loopback-only or in their own network namespace.
# Each test gets its own DDS domain id (TANDEM_DOMAIN_ID) so that tests may run in parallel.
set(TANDEM_TEST_DOMAIN_BASE 100)
set(_domain ${TANDEM_TEST_DOMAIN_BASE})

# Helper programs used by the tests (e.g. a bus peer process): tests/integration/tools/*.cpp.
file(GLOB integration_tools CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
foreach(src ${integration_tools})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE tandem_bus tandem_msgs Threads::Threads)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
endforeach()

# GoogleTest integration tests: one executable per bus_*_test.cpp, one CTest test per file;
# bus_contract_test (the contract, value-parametrised over the vendors) once per vendor, so that
# each process maps only the vendor it tests: bus_contract_test_fastdds, _cyclonedds.
file(GLOB bus_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bus_*_test.cpp)
foreach(src ${bus_tests})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE tandem_bus tandem_msgs tandem_record GTest::gtest_main Threads::Threads)
  target_compile_definitions(${name} PRIVATE TANDEM_TEST_BIN_DIR="${CMAKE_BINARY_DIR}/tests")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  foreach(tool ${integration_tools})
    get_filename_component(tool_name ${tool} NAME_WE)
    add_dependencies(${name} ${tool_name})
  endforeach()
  if(name STREQUAL "bus_contract_test")
    foreach(vendor fastdds cyclonedds)
      math(EXPR _domain "${_domain} + 1")
      set(upper FastDds)
      if(vendor STREQUAL "cyclonedds")
        set(upper CycloneDds)
      endif()
      add_test(NAME ${name}_${vendor} COMMAND ${name} --gtest_filter=Vendors/BusContract.*/${vendor}:${upper}Backend.*)
      set_tests_properties(${name}_${vendor} PROPERTIES LABELS integration TIMEOUT 180
                           ENVIRONMENT "TANDEM_DOMAIN_ID=${_domain}")
    endforeach()
    continue()
  endif()
  math(EXPR _domain "${_domain} + 1")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS integration TIMEOUT 120
                       ENVIRONMENT "TANDEM_DOMAIN_ID=${_domain}")
endforeach()

# System tests driven by Python (the tandem runner): integration/*_test.py. A script whose
# every case was skipped exits 77 (tandem_testlib.main), which CTest reports as skipped; so
# does every tests/*/ directory that registers such scripts. A case that may be skipped lives
# in a script of its own (e.g. tests/fault/hot_standby_takeover_test.py): a partly skipped
# script would pass.
file(GLOB py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.py)
foreach(src ${py_tests})
  get_filename_component(name ${src} NAME_WE)
  math(EXPR _domain "${_domain} + 1")
  add_test(NAME ${name} COMMAND ${Python3_EXECUTABLE} ${src})
  set_tests_properties(${name} PROPERTIES LABELS integration TIMEOUT 600 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
                       ENVIRONMENT "TANDEM_DOMAIN_ID=${_domain};TANDEM_BUILD_DIR=${CMAKE_BINARY_DIR};TANDEM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endforeach()
