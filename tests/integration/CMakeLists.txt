# Multi-process integration tests on loopback DDS (deploy/dds/loopback.xml), each on its own domain id.
# The Python harness starts and stops every process a test needs.
add_executable(forge_agent forge_agent.cc)
target_link_libraries(forge_agent PRIVATE gaitopt_wire gaitopt_program nlohmann_json::nlohmann_json)

# Debian's interpreter, whose numpy the tests use as their reference, wherever another python3 is first on PATH.
if(EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)

function(gaitopt_integration_test name domain)
  add_test(NAME integration.${name}
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/${name}_test.py
                   --bindir ${PROJECT_BINARY_DIR} --srcdir ${PROJECT_SOURCE_DIR} --domain ${domain})
  set_tests_properties(integration.${name} PROPERTIES TIMEOUT 300 LABELS integration)
endfunction()

gaitopt_integration_test(random_study 101)
gaitopt_integration_test(server_restart 102)
gaitopt_integration_test(agent_killed 103)
gaitopt_integration_test(forged_results 104)
gaitopt_integration_test(bad_input 105)
gaitopt_integration_test(many_agents 106)
gaitopt_integration_test(calibration 110)
gaitopt_integration_test(robot_emulator 120)
gaitopt_integration_test(robot_safety 121)
gaitopt_integration_test(robot_mocap_backends 131)
gaitopt_integration_test(robot_check 132)
gaitopt_integration_test(robot_battery 136)
gaitopt_integration_test(imu_study 137)
gaitopt_integration_test(robot_imu 162)
# The robot agent's real-time loop against the real-time emulator: their traces are compared with the
# emulator's record to the millimetre, so these run alone, not beside tests that load both cores.
set_tests_properties(integration.robot_emulator integration.robot_safety integration.robot_mocap_backends
                     integration.robot_check
                     integration.robot_battery integration.robot_imu PROPERTIES RUN_SERIAL TRUE)
gaitopt_integration_test(ucl_study 112)
gaitopt_integration_test(install 113)
gaitopt_integration_test(two_servers 114)
gaitopt_integration_test(duplicate_agent 115)
gaitopt_integration_test(full_disk 116)
set_tests_properties(integration.full_disk PROPERTIES SKIP_RETURN_CODE 77)
gaitopt_integration_test(units 134)
gaitopt_integration_test(lab_network 135)  # in network namespaces of its own; the robot's real-time loop
set_tests_properties(integration.lab_network PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
set_tests_properties(integration.units PROPERTIES SKIP_RETURN_CODE 77)
gaitopt_integration_test(chaos 117)
gaitopt_integration_test(stalled_server 118)
gaitopt_integration_test(secured 119)
gaitopt_integration_test(secured_capture 122)
gaitopt_integration_test(plots 127)
gaitopt_integration_test(study_management 128)
gaitopt_integration_test(secured_robot 123)  # and ROS 2 domain 126
set_tests_properties(integration.secured_robot PROPERTIES RUN_SERIAL TRUE)
set_tests_properties(integration.secured_capture PROPERTIES SKIP_RETURN_CODE 77)
gaitopt_integration_test(web_dashboard 129)
# Chromium is several busy processes: it runs alone, so the DDS Security handshakes and real-time loops of
# the other tests do not share the two cores with it.
set_tests_properties(integration.web_dashboard PROPERTIES RUN_SERIAL TRUE)
