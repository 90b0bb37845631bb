gaitopt_cc_test(NAME web_test
  SRCS dashboard_test.cc
  DEPS gaitopt_web gaitopt_server_core gaitopt_storage nlohmann_json::nlohmann_json PkgConfig::CPP_HTTPLIB)
