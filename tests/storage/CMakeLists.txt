gaitopt_cc_test(NAME storage_test
  SRCS server_store_test.cc outbox_test.cc
  DEPS gaitopt_storage SQLite::SQLite3 nlohmann_json::nlohmann_json)
