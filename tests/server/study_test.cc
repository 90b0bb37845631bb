// Tests of study files: the example parses with defaults filled in, every kind of bad input
// is refused with a message naming the field's JSON path and the allowed range, and the normalised JSON
// the database stores parses back to the same config.
#include "study/study.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

namespace gaitopt::server {
namespace {

using nlohmann::json;

// The example study file with an algorithm this build has (it ships random and grid, not ucl).
json ExampleStudy() {
  return json::parse(R"({
    "name": "qrhex-bound",
    "algorithm": {"name": "random", "seed": 1},
    "budget": 20,
    "space": [
      {"name": "duty",       "lower": 0.2,  "upper": 0.8, "steps": 13},
      {"name": "sweep_rad",  "lower": 0.3,  "upper": 2.5, "steps": 12},
      {"name": "offset_rad", "lower": -1.0, "upper": 1.0, "steps": 11}
    ],
    "gait":  {"frequency_hz": 3.4, "leg_phase_rad": [0, 0, 3.14159265, 3.14159265]},
    "trial": {"duration_s": 30, "sample_rate_hz": 100, "settle_s": 2},
    "cost":  {"alpha": 0.5, "harmonics": 10, "window_hz": 1.0}
  })");
}

// A 3 x 2 grid study with no budget (the grid's own size is the default).
json GridStudy() {
  return json::parse(R"({
    "name": "grid-3x2",
    "algorithm": {"name": "grid", "repeats": 2},
    "space": [
      {"name": "duty",      "lower": 0.2, "upper": 0.8, "steps": 3},
      {"name": "sweep_rad", "lower": 0.3, "upper": 2.5, "steps": 2}
    ],
    "gait": {"offset_rad": 0.1}
  })");
}

StudyConfig MustParse(const json& study) {
  Result<StudyConfig> config = ParseStudy(study.dump());
  EXPECT_TRUE(config.ok()) << config.message();
  return config.ok() ? *config : StudyConfig{};
}

// The refusal of `study`, or a failure when it parses.
::testing::AssertionResult RefusedWith(const json& study, const std::string& field, const std::string& detail) {
  Result<StudyConfig> config = ParseStudy(study.dump());
  if (config.ok()) return ::testing::AssertionFailure() << "accepted: " << study.dump();
  const std::string& message = config.message();
  if (message.rfind("study file: " + field + ": ", 0) != 0)
    return ::testing::AssertionFailure() << "\"" << message << "\" does not name field \"" << field << "\"";
  if (message.find(detail) == std::string::npos)
    return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << detail << "\"";
  return ::testing::AssertionSuccess();
}

json With(json study, const std::function<void(json&)>& change) {
  change(study);
  return study;
}

void ExpectSameConfig(const StudyConfig& a, const StudyConfig& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.algorithm, b.algorithm);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.repeats, b.repeats);
  EXPECT_EQ(a.budget, b.budget);
  ASSERT_EQ(a.space.size(), b.space.size());
  for (std::size_t i = 0; i < a.space.size(); ++i) {
    EXPECT_EQ(a.space[i].name, b.space[i].name) << i;
    EXPECT_EQ(a.space[i].lower, b.space[i].lower) << i;
    EXPECT_EQ(a.space[i].upper, b.space[i].upper) << i;
    EXPECT_EQ(a.space[i].steps, b.space[i].steps) << i;
  }
  EXPECT_EQ(a.gait.frequency_hz, b.gait.frequency_hz);
  EXPECT_EQ(a.gait.duty, b.gait.duty);
  EXPECT_EQ(a.gait.sweep_rad, b.gait.sweep_rad);
  EXPECT_EQ(a.gait.offset_rad, b.gait.offset_rad);
  EXPECT_EQ(a.gait.leg_phase_rad, b.gait.leg_phase_rad);
  EXPECT_EQ(a.trial.duration_s, b.trial.duration_s);
  EXPECT_EQ(a.trial.sample_rate_hz, b.trial.sample_rate_hz);
  EXPECT_EQ(a.trial.settle_s, b.trial.settle_s);
  EXPECT_EQ(a.trial.lease_grace_s, b.trial.lease_grace_s);
  EXPECT_EQ(a.cost.alpha, b.cost.alpha);
  EXPECT_EQ(a.cost.harmonics, b.cost.harmonics);
  EXPECT_EQ(a.cost.window_hz, b.cost.window_hz);
  EXPECT_EQ(a.cost.settle_s, b.cost.settle_s);
  EXPECT_EQ(a.cost.taper, b.cost.taper);
  EXPECT_EQ(a.cost.height_source, b.cost.height_source);
  EXPECT_EQ(a.prior_study, b.prior_study);
}

// --- What parses -------------------------------------------------------------------------------------

TEST(ParseStudy, DesignExampleParsesWithEveryValue) {
  const StudyConfig config = MustParse(ExampleStudy());
  EXPECT_EQ(config.name, "qrhex-bound");
  EXPECT_EQ(config.algorithm, "random");
  EXPECT_EQ(config.seed, 1u);
  EXPECT_EQ(config.repeats, 1);
  EXPECT_EQ(config.budget, 20);
  ASSERT_EQ(config.space.size(), 3u);
  EXPECT_EQ(config.space[1].name, "sweep_rad");
  EXPECT_EQ(config.space[1].lower, 0.3);
  EXPECT_EQ(config.space[1].upper, 2.5);
  EXPECT_EQ(config.space[1].steps, 12);
  EXPECT_EQ(config.gait.frequency_hz, 3.4);
  EXPECT_EQ(config.gait.leg_phase_rad[2], 3.14159265);
  EXPECT_EQ(config.trial.duration_s, 30.0);
  EXPECT_EQ(config.trial.lease_grace_s, TrialSettings{}.lease_grace_s);  // not in the file: default
  EXPECT_EQ(config.cost.settle_s, 2.0);  // the cost ignores what the trial settles for
  EXPECT_FALSE(config.prior_study.has_value());
}

TEST(ParseStudy, DesignExampleWithPriorNamesThePriorStudy) {
  // The parser does not know which studies exist; the scheduler refuses a missing prior.
  const StudyConfig config = MustParse(With(ExampleStudy(), [](json& s) { s["prior"] = {{"study", "qrhex-sim"}}; }));
  EXPECT_EQ(config.prior_study, "qrhex-sim");
}

TEST(ParseStudy, DesignExampleWithUclAndAPriorParses) {
  const StudyConfig config = MustParse(With(ExampleStudy(), [](json& s) {
    s["algorithm"]["name"] = "ucl";
    s["prior"] = {{"study", "qrhex-sim"}};
  }));
  EXPECT_EQ(config.algorithm, "ucl");
  EXPECT_EQ(config.prior_study, "qrhex-sim");
}

TEST(ParseStudy, OmittedSectionsGetTheDocumentedDefaults) {
  json study = ExampleStudy();
  study.erase("trial");
  study.erase("cost");
  study["gait"].erase("frequency_hz");
  study["gait"].erase("leg_phase_rad");
  study["algorithm"].erase("seed");
  const StudyConfig config = MustParse(study);
  const TrialSettings trial;
  const CostSettings cost;
  const BuehlerGait gait;
  EXPECT_EQ(config.seed, 1u);
  EXPECT_EQ(config.trial.duration_s, trial.duration_s);
  EXPECT_EQ(config.trial.sample_rate_hz, trial.sample_rate_hz);
  EXPECT_EQ(config.trial.settle_s, trial.settle_s);
  EXPECT_EQ(config.trial.lease_grace_s, trial.lease_grace_s);
  EXPECT_EQ(config.cost.alpha, cost.alpha);
  EXPECT_EQ(config.cost.harmonics, cost.harmonics);
  EXPECT_EQ(config.cost.window_hz, cost.window_hz);
  EXPECT_EQ(config.cost.taper, Taper::kNone);  // the paper's plain FFT
  EXPECT_EQ(config.gait.frequency_hz, gait.frequency_hz);
  EXPECT_EQ(config.gait.leg_phase_rad, gait.leg_phase_rad);
}

TEST(ParseStudy, GridBudgetDefaultsToArmsTimesRepeats) {
  const StudyConfig config = MustParse(GridStudy());
  EXPECT_EQ(config.repeats, 2);
  EXPECT_EQ(config.budget, 3 * 2 * 2);
}

// --- What is refused, and how it is explained -------------------------------------------------------

TEST(ParseStudy, RefusesTextThatIsNotJson) {
  Result<StudyConfig> config = ParseStudy("{\"name\": \"qrhex\",");
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.message().find("not valid JSON"), std::string::npos) << config.message();
}

TEST(ParseStudy, RefusesATopLevelTypo) {
  json study = ExampleStudy();
  study["budjet"] = study["budget"];
  EXPECT_TRUE(RefusedWith(study, "budjet", "unknown key"));
}

TEST(ParseStudy, RefusesUnknownNestedKeysByTheirPath) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["trial"]["duration"] = 30; }), "trial.duration",
                          "unknown key"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][2]["step"] = 11; }), "space[2].step",
                          "unknown key"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["cost"]["window"] = 1.0; }), "cost.window",
                          "unknown key"));
}

TEST(ParseStudy, RefusesAMissingName) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s.erase("name"); }), "name", "is required"));
}

TEST(ParseStudy, RefusesNamesWithCharactersOutsideTheAllowedSet) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["name"] = "qrhex bound"; }), "name",
                          "letters, digits, '_', '.' or '-'"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["name"] = "-leading-dash"; }), "name",
                          "got '-leading-dash'"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["name"] = std::string(65, 'a'); }), "name", "1-64"));
}

TEST(ParseStudy, RefusesAlgorithmsThisBuildLacks) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["algorithm"]["name"] = "simplex"; }),
                          "algorithm.name", "must be one of random, grid, nelder-mead, annealing"));
}

TEST(ParseStudy, RefusesAnEmptySpace) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"] = json::array(); }), "space",
                          "1 to 4 parameters"));
}

TEST(ParseStudy, RefusesAParameterThatIsNotAGaitField) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][1]["name"] = "stride_m"; }), "space[1].name",
                          "must be one of duty, sweep_rad, offset_rad, frequency_hz; got 'stride_m'"));
}

TEST(ParseStudy, RefusesAParameterListedTwice) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][2]["name"] = "duty"; }), "space[2].name",
                          "'duty' appears twice"));
}

TEST(ParseStudy, RefusesLowerNotBelowUpper) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][1]["upper"] = 0.2; }), "space[1].upper",
                          "must be greater than lower (0.3), got 0.2"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][1]["upper"] = 0.3; }), "space[1].upper",
                          "must be greater than lower (0.3), got 0.3"));
}

TEST(ParseStudy, RefusesStepsOutsideTwoToAThousand) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][0]["steps"] = 1; }), "space[0].steps",
                          "must be in [2, 1000], got 1"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][0]["steps"] = 1001; }), "space[0].steps",
                          "must be in [2, 1000], got 1001"));
}

TEST(ParseStudy, RefusesDutyOutsideTheOpenUnitInterval) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][0]["upper"] = 1.0; }), "space[0].upper",
                          "must be in (0, 1), got 1"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["space"][0]["lower"] = 0.0; }), "space[0].lower",
                          "must be in (0, 1), got 0"));
  json fixed_duty = ExampleStudy();
  fixed_duty["space"].erase(0);
  fixed_duty["gait"]["duty"] = 1.2;
  EXPECT_TRUE(RefusedWith(fixed_duty, "gait.duty", "must be in (0, 1), got 1.2"));
}

TEST(ParseStudy, RefusesAGaitFieldThatIsAlsoSearched) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["gait"]["duty"] = 0.5; }), "gait.duty",
                          "is searched in space"));
}

TEST(ParseStudy, RefusesAFixedGaitFieldThatIsMissing) {
  json study = ExampleStudy();
  study["space"].erase(0);  // duty is neither searched nor fixed
  EXPECT_TRUE(RefusedWith(study, "gait.duty", "is required"));
}

TEST(ParseStudy, RefusesLegPhasesOfTheWrongLengthOrRange) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["gait"]["leg_phase_rad"] = {0, 0, 3.14}; }),
                          "gait.leg_phase_rad", "array of 4 phases"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["gait"]["leg_phase_rad"][2] = 6.3; }),
                          "gait.leg_phase_rad[2]", "must be in [0, 2*pi), got 6.3"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["gait"]["leg_phase_rad"][0] = -0.1; }),
                          "gait.leg_phase_rad[0]", "must be in [0, 2*pi), got -0.1"));
}

TEST(ParseStudy, RefusesTrialDurationOutsideItsRange) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["trial"]["duration_s"] = 0; }), "trial.duration_s",
                          "must be in (0, 600], got 0"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["trial"]["duration_s"] = 601; }), "trial.duration_s",
                          "must be in (0, 600], got 601"));
}

TEST(ParseStudy, RefusesSampleRateOutsideItsRange) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["trial"]["sample_rate_hz"] = 0.5; }),
                          "trial.sample_rate_hz", "must be in [1, 2000], got 0.5"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["trial"]["sample_rate_hz"] = 2001; }),
                          "trial.sample_rate_hz", "must be in [1, 2000], got 2001"));
}

TEST(ParseStudy, RefusesSettleTimeOutsideTheTrial) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["trial"]["settle_s"] = -1; }), "trial.settle_s",
                          "must be in [0, 30), got -1"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["trial"]["settle_s"] = 30; }), "trial.settle_s",
                          "must be in [0, 30), got 30"));
}

TEST(ParseStudy, RefusesASettleTimeLeavingLessThanOneSecondToScore) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["trial"]["settle_s"] = 29.5; }), "trial.settle_s",
                          "at least 1 s"));
}

TEST(ParseStudy, RefusesAWindowNotBelowTheDrivingFrequency) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["cost"]["window_hz"] = 3.4; }), "cost.window_hz",
                          "must be in (0, 3.4), got 3.4"));
  // When the frequency is searched, the window must stay below the lowest frequency the study may try.
  json searched = ExampleStudy();
  searched["gait"].erase("frequency_hz");
  searched["space"].push_back({{"name", "frequency_hz"}, {"lower", 2.0}, {"upper", 5.0}, {"steps", 4}});
  searched["cost"]["window_hz"] = 2.5;
  EXPECT_TRUE(RefusedWith(searched, "cost.window_hz", "must be in (0, 2), got 2.5"));
}

TEST(ParseStudy, ReadsTheCostTaperAndRefusesOthersByName) {
  const StudyConfig hann = MustParse(With(ExampleStudy(), [](json& s) { s["cost"]["taper"] = "hann"; }));
  EXPECT_EQ(hann.cost.taper, Taper::kHann);
  // The normalised file names the taper, so a stored study keeps the cost it was created with.
  EXPECT_EQ(json::parse(StudyToJson(hann))["cost"]["taper"], "hann");
  EXPECT_EQ(MustParse(json::parse(StudyToJson(hann))).cost.taper, Taper::kHann);
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["cost"]["taper"] = "hamming"; }), "cost.taper",
                          "must be one of none, hann; got 'hamming'"));
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["cost"]["taper"] = 1; }), "cost.taper", "must be a string"));
}

TEST(ParseStudy, ReadsTheHeightSourceAndRefusesOthersByName) {
  EXPECT_EQ(MustParse(ExampleStudy()).cost.height_source, "mocap");
  const StudyConfig imu = MustParse(With(ExampleStudy(), [](json& s) { s["cost"]["height_source"] = "imu"; }));
  EXPECT_EQ(imu.cost.height_source, "imu");
  EXPECT_EQ(json::parse(StudyToJson(imu))["cost"]["height_source"], "imu");
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["cost"]["height_source"] = "sonar"; }),
                          "cost.height_source", "must be one of mocap, imu; got 'sonar'"));
}

TEST(ParseStudy, RefusesARandomStudyWithoutBudget) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s.erase("budget"); }), "budget", "is required"));
}

TEST(ParseStudy, RefusesAGridBudgetAboveArmsTimesRepeats) {
  EXPECT_TRUE(RefusedWith(With(GridStudy(), [](json& s) { s["budget"] = 13; }), "budget", "must be in [1, 12], got 13"));
  EXPECT_TRUE(MustParse(With(GridStudy(), [](json& s) { s["budget"] = 12; })).budget == 12);
}

TEST(ParseStudy, RefusesRepeatsOnARandomStudy) {
  EXPECT_TRUE(RefusedWith(With(ExampleStudy(), [](json& s) { s["algorithm"]["repeats"] = 3; }), "algorithm.repeats",
                          "only meaningful for the grid algorithm"));
}

// --- Normalised JSON and points --------------------------------------------------------------------

TEST(StudyToJson, RoundTripsTheDesignExampleWithPrior) {
  const StudyConfig config = MustParse(With(ExampleStudy(), [](json& s) { s["prior"] = {{"study", "qrhex-sim"}}; }));
  const StudyConfig again = MustParse(json::parse(StudyToJson(config)));
  ExpectSameConfig(config, again);
}

TEST(StudyToJson, RoundTripsAGridWithRepeatsAndNonDefaultSettings) {
  json study = GridStudy();
  study["algorithm"]["seed"] = 18446744073709551615ULL;
  study["budget"] = 7;
  study["gait"]["frequency_hz"] = 2.7;
  study["gait"]["leg_phase_rad"] = {0.1, 1.7, 3.3, 6.2};
  study["trial"] = {{"duration_s", 12.5}, {"sample_rate_hz", 250}, {"settle_s", 0.7}, {"lease_grace_s", 4.5}};
  study["cost"] = {{"alpha", 0.125}, {"harmonics", 7}, {"window_hz", 0.3}};
  const StudyConfig config = MustParse(study);
  ExpectSameConfig(config, MustParse(json::parse(StudyToJson(config))));
}

TEST(StudyToJson, RoundTripsASearchedFrequency) {
  json study = ExampleStudy();
  study["gait"].erase("frequency_hz");
  study["space"].push_back({{"name", "frequency_hz"}, {"lower", 2.0}, {"upper", 5.0}, {"steps", 4}});
  const StudyConfig config = MustParse(study);
  ExpectSameConfig(config, MustParse(json::parse(StudyToJson(config))));
}

TEST(StudyConfig, GaitAtPutsPointValuesIntoTheFieldsTheSpaceNames) {
  json study = ExampleStudy();
  // Space order different from the gait's field order: offset first, then frequency.
  study["space"] = {{{"name", "offset_rad"}, {"lower", -1.0}, {"upper", 1.0}, {"steps", 3}},
                    {{"name", "frequency_hz"}, {"lower", 2.0}, {"upper", 5.0}, {"steps", 4}}};
  study["gait"] = {{"duty", 0.45}, {"sweep_rad", 1.1}, {"leg_phase_rad", {0.0, 0.0, 3.0, 3.0}}};
  const StudyConfig config = MustParse(study);
  const BuehlerGait gait = config.GaitAt({-0.25, 4.5});
  EXPECT_EQ(gait.offset_rad, -0.25);
  EXPECT_EQ(gait.frequency_hz, 4.5);
  EXPECT_EQ(gait.duty, 0.45);
  EXPECT_EQ(gait.sweep_rad, 1.1);
  EXPECT_EQ(gait.leg_phase_rad[2], 3.0);
  EXPECT_EQ(config.ParameterNames(), (std::vector<std::string>{"offset_rad", "frequency_hz"}));
}

TEST(StudyConfig, GridSizeIsTheProductOfSteps) {
  EXPECT_EQ(MustParse(ExampleStudy()).GridSize(), 13 * 12 * 11);
  EXPECT_EQ(MustParse(GridStudy()).GridSize(), 3 * 2);
}

// Reading checks types and keys only; the ranges are Valid's, which says what ParseStudy says.
TEST(ReadStudy, ReadsOutOfRangeValuesThatValidThenRefuses) {
  const json study = With(ExampleStudy(), [](json& s) { s["budget"] = 0; s["cost"]["alpha"] = 2; });
  Result<StudyConfig> read = ReadStudy(study.dump());
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_EQ(read->budget, 0);
  EXPECT_EQ(read->cost.alpha, 2.0);
  std::string why;
  EXPECT_FALSE(read->Valid(&why));
  EXPECT_EQ("study file: " + why, ParseStudy(study.dump()).message());
}

TEST(ReadStudy, RefusesWrongTypesAndIntegersAnIntCannotHold) {
  EXPECT_EQ(ReadStudy(With(ExampleStudy(), [](json& s) { s["budget"] = "20"; }).dump()).message(),
            "study file: budget: must be an integer");
  EXPECT_EQ(ReadStudy(With(ExampleStudy(), [](json& s) { s["budget"] = 4294967316LL; }).dump()).message(),
            "study file: budget: must be a 32-bit integer, got 4294967316");
  EXPECT_EQ(ReadStudy(With(ExampleStudy(), [](json& s) { s["space"][0]["steps"] = -4294967296LL; }).dump()).message(),
            "study file: space[0].steps: must be a 32-bit integer, got -4294967296");
}

// A config built in code gets the message a study file with the same values would get.
TEST(StudyConfigValid, RefusesABuiltConfigWithTheStudyFilePath) {
  StudyConfig config = MustParse(ExampleStudy());
  std::string why;
  EXPECT_TRUE(config.Valid(&why)) << why;
  config.space[1].upper = 7.0;
  EXPECT_FALSE(config.Valid(&why));
  EXPECT_EQ(why, "space[1].upper: must be in [0, 6.28319), got 7");
  config = MustParse(ExampleStudy());
  config.trial.sample_rate_hz = 0.5;
  EXPECT_FALSE(config.Valid(&why));
  EXPECT_EQ(why, "trial.sample_rate_hz: must be in [1, 2000], got 0.5");
  config = MustParse(ExampleStudy());
  config.gait.frequency_hz = 0.8;  // below the 1 Hz cost window
  EXPECT_FALSE(config.Valid(&why));
  EXPECT_EQ(why, "cost.window_hz: must be in (0, 0.8), got 1");
}

// Fields a file never spells but a built config can get wrong.
TEST(StudyConfigValid, RefusesACostSettleTimeOtherThanTheTrials) {
  StudyConfig config = MustParse(ExampleStudy());
  config.cost.settle_s = 3.0;
  std::string why;
  EXPECT_FALSE(config.Valid(&why));
  EXPECT_EQ(why, "cost.settle_s: must equal trial.settle_s (2), got 3");
  config = MustParse(ExampleStudy());
  config.algorithm = "bayes";
  EXPECT_FALSE(config.Valid(&why));
  EXPECT_EQ(why, "algorithm.name: must be one of random, grid, nelder-mead, annealing, ucl; got 'bayes'");
}

}  // namespace
}  // namespace gaitopt::server
