# The read verbs' documents (study list and show, trials, best, posterior, regret, agents, events) and the
# control verbs that store (calibrations), built in one place from the store: the server answers with them,
# and `gaitopt --db` and `gaitopt-sim calibrate --db` read a database file through StudyFile.
gaitopt_cc_library(NAME gaitopt_query
  SRCS queries.cc control.cc regret.cc study_file.cc posterior_snapshot.cc
  HDRS queries.h control.h regret.h study_file.h posterior_snapshot.h
  DEPS gaitopt_gait gaitopt_storage gaitopt_study nlohmann_json::nlohmann_json
  PRIVATE_DEPS gaitopt_json)
