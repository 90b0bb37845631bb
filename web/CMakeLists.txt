# gaitopt-web, the read-only web dashboard (cpp-httplib, Debian's libcpp-httplib-dev). Its script and
# style sheet are compiled in (assets.h, generated from static/ at configure time).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS static/dashboard.js static/dashboard.css)
file(READ static/dashboard.js GAITOPT_WEB_JS)
file(READ static/dashboard.css GAITOPT_WEB_CSS)
configure_file(assets.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/web/assets.h @ONLY)

gaitopt_cc_library(NAME gaitopt_web
  SRCS dashboard.cc
  HDRS dashboard.h
  DEPS gaitopt_gait
  PRIVATE_DEPS gaitopt_query gaitopt_plot gaitopt_storage nlohmann_json::nlohmann_json PkgConfig::CPP_HTTPLIB)
target_include_directories(gaitopt_web PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

gaitopt_cc_binary(NAME gaitopt-web
  SRCS web_main.cc
  DEPS gaitopt_web gaitopt_program)
