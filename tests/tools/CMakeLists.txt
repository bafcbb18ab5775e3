# Tests of the Python tools (runner, plot): tests/tools/*_test.py, label unit; the ones that
# fly real faulted missions are registered below with label fault. None of their cases skips
# when CTest runs them (what they need is the build's: a missing piece fails).
file(GLOB tool_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.py)
set(tool_fault_tests campaign_reduced_test campaign_chain_test campaign_agent_test campaign_dart_test)
foreach(src ${tool_tests})
  get_filename_component(name ${src} NAME_WE)
  if(name IN_LIST tool_fault_tests)
    continue()
  endif()
  add_test(NAME ${name} COMMAND ${Python3_EXECUTABLE} -m unittest -v ${name}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES LABELS unit TIMEOUT 300
                       ENVIRONMENT "TANDEM_BUILD_DIR=${CMAKE_BINARY_DIR};TANDEM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endforeach()

# Fault campaigns in process (tandem campaign): campaign_reduced_test, the issue's reduced
# campaign (every stage x kill, stop 0.2 s, delay 5 ms x 20 times, lockstep and realtime, but
# the agent's kill: 680 paper missions, every one safe); campaign_chain_test, the other kinds x
# 10 times, lockstep (every stage x kill+restart, delay 20 ms; the chain's stages x stop 2 s,
# drop 50 %, corrupt: 270, every one safe); campaign_agent_test, the agents' kill (40),
# asserted where physics allows a landing; campaign_dart_test, the chain's stages killed at 3
# moments in the DART world, lockstep and realtime (30, every one safe).
foreach(name ${tool_fault_tests})
  add_test(NAME ${name} COMMAND ${Python3_EXECUTABLE} -m unittest -v ${name}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES LABELS fault TIMEOUT 3600
                       ENVIRONMENT "TANDEM_BUILD_DIR=${CMAKE_BINARY_DIR};TANDEM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endforeach()
