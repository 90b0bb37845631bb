// Internal to gaitopt_study: the rule on a space's parameter names, which the reader needs (the names
// decide which gait fields a file must give) and StudyConfig::Valid applies to configs built in code.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "study/study.h"

namespace gaitopt::detail {

struct FieldError {
  std::string path;     // the field's study-file path, e.g. "space[1].name"
  std::string message;  // what is wrong with it
};

// nullopt when the space has 1 to 4 parameters, each a searchable gait field named once; else the first
// field that breaks the rule.
std::optional<FieldError> SpaceNamesError(const std::vector<ParameterRange>& space);

}  // namespace gaitopt::detail
