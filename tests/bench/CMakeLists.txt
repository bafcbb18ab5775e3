# The benchmark harness in CI: `tandem bench --quick` must complete and write every section.
# Label "bench"; in the default ctest run (no label filter). RUN_SERIAL: it measures, and it
# starts up to 14 processes. It asserts completeness, never speed.
set(_domain 200)
file(GLOB bench_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.py)
foreach(src ${bench_tests})
  get_filename_component(name ${src} NAME_WE)
  math(EXPR _domain "${_domain} + 1")
  add_test(NAME ${name} COMMAND ${Python3_EXECUTABLE} ${src})
  set_tests_properties(${name} PROPERTIES LABELS bench TIMEOUT 600 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
                       ENVIRONMENT "TANDEM_DOMAIN_ID=${_domain};TANDEM_BUILD_DIR=${CMAKE_BINARY_DIR};TANDEM_SOURCE_DIR=${CMAKE_SOURCE_DIR};PYTHONPATH=${CMAKE_SOURCE_DIR}/tests/integration")
endforeach()
