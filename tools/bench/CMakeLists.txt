# Benchmarks (not tests): `cmake --build build --target bench_sim` prints tandem-sim's speed.
add_custom_target(bench_sim
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/sim_speed.py --bin ${CMAKE_BINARY_DIR}/bin
          --out ${CMAKE_BINARY_DIR}/bench/sim_speed.json
  COMMAND ${CMAKE_COMMAND} -E echo ""
  DEPENDS tandem-sim
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
  COMMENT "tandem-sim speed on the paper mission"
  VERBATIM)
