# What `cmake --install` puts beside the programs: the systemd units (ExecStart pointing at the bin/ of the
# prefix installed into, also with `cmake --install --prefix`), the example DDS configs, robot configs,
# model files, study files and sysctl settings, the robot unit's drop-in example, deploy/system-install
# (the gaitopt user, state and config folders), and the documentation.
foreach(unit gaitopt-server.service gaitopt-robot.service gaitopt-sim@.service)
  install(CODE "
    file(READ \"${CMAKE_CURRENT_SOURCE_DIR}/systemd/${unit}\" text)
    string(REPLACE \"/usr/local/bin/\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/\" text \"\${text}\")
    set(unit_dir \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\")
    message(STATUS \"Installing: \${unit_dir}/${unit}\")
    file(WRITE \"\${unit_dir}/${unit}\" \"\${text}\")
  ")
endforeach()
install(DIRECTORY dds models robots studies sysctl.d DESTINATION ${CMAKE_INSTALL_DATADIR}/gaitopt)
install(DIRECTORY systemd/examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/gaitopt/systemd)
install(PROGRAMS system-install DESTINATION ${CMAKE_INSTALL_DATADIR}/gaitopt)
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
