# The compose deployment with podman, for real: images built locally, one container per
# service on an internal network, the paper mission flown, `down` leaving nothing behind.
# Slow (image build and a container run: minutes), so it is not part of the default run:
#   cmake -S . -B build -DTANDEM_COMPOSE_TESTS=ON && ctest --test-dir build -L compose --output-on-failure
option(TANDEM_COMPOSE_TESTS "register the podman compose test (label compose; slow, needs root and podman)" OFF)
if(TANDEM_COMPOSE_TESTS)
  add_test(NAME compose_podman_test COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/compose_podman_test.py)
  set_tests_properties(compose_podman_test PROPERTIES LABELS compose TIMEOUT 1800 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
                       ENVIRONMENT "TANDEM_DOMAIN_ID=0;TANDEM_BUILD_DIR=${CMAKE_BINARY_DIR};TANDEM_SOURCE_DIR=${CMAKE_SOURCE_DIR};PYTHONPATH=${CMAKE_SOURCE_DIR}/tests/integration")
endif()
