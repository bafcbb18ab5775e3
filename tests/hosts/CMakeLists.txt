# Multi-host runs: every host a network namespace the test's runner creates and removes
# (tandem run --hosts); real DDS between them, link faults on their links. Needs root.
# Labels "integration;hosts".
set(_domain 200)
file(GLOB hosts_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.py)
foreach(src ${hosts_tests})
  get_filename_component(name ${src} NAME_WE)
  math(EXPR _domain "${_domain} + 1")
  add_test(NAME ${name} COMMAND ${Python3_EXECUTABLE} ${src})
  set_tests_properties(${name} PROPERTIES LABELS "integration;hosts" TIMEOUT 900 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
                       ENVIRONMENT "TANDEM_DOMAIN_ID=${_domain};TANDEM_BUILD_DIR=${CMAKE_BINARY_DIR};TANDEM_SOURCE_DIR=${CMAKE_SOURCE_DIR};PYTHONPATH=${CMAKE_SOURCE_DIR}/tests/integration")
endforeach()
