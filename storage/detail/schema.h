// The schema, one migration per PRAGMA user_version step. Internal to storage/.
#pragma once

namespace gaitopt::storage::detail {

// kMigrations[i] takes a database from user_version i to i + 1.
inline constexpr const char* kServerMigrations[] = {
    R"sql(
CREATE TABLE studies (
  id                INTEGER PRIMARY KEY,
  name              TEXT NOT NULL UNIQUE,
  config_json       TEXT NOT NULL,
  algorithm         TEXT NOT NULL,
  state             TEXT NOT NULL CHECK (state IN ('running', 'completed')),
  seed              INTEGER NOT NULL,
  budget            INTEGER NOT NULL CHECK (budget > 0),
  created_unix_ms   INTEGER NOT NULL,
  completed_unix_ms INTEGER,
  next_step         INTEGER NOT NULL DEFAULT 1
);
CREATE TABLE trials (
  id                  INTEGER PRIMARY KEY AUTOINCREMENT,
  study_id            INTEGER NOT NULL REFERENCES studies(id),
  seq                 INTEGER NOT NULL,
  parameters_json     TEXT NOT NULL,
  state               TEXT NOT NULL CHECK (state IN ('issued', 'completed', 'failed', 'abandoned')),
  agent_id            TEXT NOT NULL,
  request_seq         INTEGER NOT NULL,
  lease_token         INTEGER NOT NULL,
  deadline_unix_ms    INTEGER NOT NULL,
  issued_unix_ms      INTEGER NOT NULL,
  finished_unix_ms    INTEGER,
  retry_of            INTEGER REFERENCES trials(id),
  ask_step            INTEGER NOT NULL,
  tell_step           INTEGER,
  reason              TEXT NOT NULL DEFAULT '',
  cost                REAL,
  speed_mps           REAL,
  harmonic_score      REAL,
  reward              REAL,
  distance_m          REAL,
  energy_j            REAL,
  specific_resistance REAL,
  timing_jitter_s     REAL,
  UNIQUE (study_id, seq)
);
CREATE INDEX trials_by_request ON trials (agent_id, request_seq);
CREATE INDEX trials_by_state ON trials (state);
CREATE TABLE traces (
  trial_id       INTEGER PRIMARY KEY REFERENCES trials(id),
  sample_rate_hz REAL NOT NULL,
  samples        INTEGER NOT NULL,
  t_s            BLOB NOT NULL,
  z_m            BLOB NOT NULL,
  x_m            BLOB NOT NULL,
  y_m            BLOB NOT NULL
);
CREATE TABLE agents (
  id                 TEXT PRIMARY KEY,
  kind               TEXT NOT NULL,
  host               TEXT NOT NULL,
  pid                INTEGER NOT NULL,
  version            TEXT NOT NULL,
  state              TEXT NOT NULL,
  study              TEXT NOT NULL,
  current_trial      INTEGER NOT NULL,
  connected          INTEGER NOT NULL,
  first_seen_unix_ms INTEGER NOT NULL,
  last_seen_unix_ms  INTEGER NOT NULL
);
CREATE TABLE posteriors (
  id                   INTEGER PRIMARY KEY,
  study_id             INTEGER NOT NULL REFERENCES studies(id),
  trial_count          INTEGER NOT NULL,
  hyperparameters_json TEXT NOT NULL,
  snapshot             BLOB,
  created_unix_ms      INTEGER NOT NULL
);
CREATE TABLE events (
  id       INTEGER PRIMARY KEY,
  unix_ms  INTEGER NOT NULL,
  study_id INTEGER REFERENCES studies(id),
  trial_id INTEGER REFERENCES trials(id),
  agent_id TEXT NOT NULL DEFAULT '',
  kind     TEXT NOT NULL,
  detail   TEXT NOT NULL DEFAULT ''
);
CREATE INDEX events_by_study ON events (study_id);
)sql",
    // v2: simulator calibrations (eq. 1) stored with the physical study they were fitted to.
    R"sql(
CREATE TABLE calibrations (
  id              INTEGER PRIMARY KEY,
  study_id        INTEGER NOT NULL REFERENCES studies(id),
  created_unix_ms INTEGER NOT NULL,
  gamma_json      TEXT NOT NULL,
  sse             REAL NOT NULL,
  rms             REAL NOT NULL,
  samples         INTEGER NOT NULL,
  fit_json        TEXT NOT NULL
);
CREATE INDEX calibrations_by_study ON calibrations (study_id);
)sql",
    // v3: the DDS Security identity each agent runs as.
    R"sql(
ALTER TABLE agents ADD COLUMN identity TEXT NOT NULL DEFAULT '';
ALTER TABLE agents ADD COLUMN identity_expires_unix_ms INTEGER NOT NULL DEFAULT 0;
ALTER TABLE agents ADD COLUMN authenticated INTEGER NOT NULL DEFAULT 0;
)sql",
    // v4: studies a lab stops for a while or archives out of sight.
    R"sql(
ALTER TABLE studies ADD COLUMN stopped INTEGER NOT NULL DEFAULT 0;
ALTER TABLE studies ADD COLUMN archived INTEGER NOT NULL DEFAULT 0;
)sql",
    // v5: gaits a lab queues by hand (`study enqueue`) and results it measured by hand (`study tell`).
    R"sql(
ALTER TABLE trials ADD COLUMN source TEXT NOT NULL DEFAULT 'optimizer'
  CHECK (source IN ('optimizer', 'enqueued', 'manual'));
CREATE TABLE queued_gaits (
  id               INTEGER PRIMARY KEY,
  study_id         INTEGER NOT NULL REFERENCES studies(id),
  parameters_json  TEXT NOT NULL,
  enqueued_unix_ms INTEGER NOT NULL,
  requested_by     TEXT NOT NULL
);
CREATE INDEX queued_gaits_by_study ON queued_gaits (study_id);
)sql",
    // v6: model updates made off the server's loop (a refit and rebuild on a worker thread), and the step
    // of the study's ask/tell clock at which each was installed, so that a replay installs it at the same
    // place. Studies created before keep updating their model inside each tell.
    R"sql(
ALTER TABLE studies ADD COLUMN background_models INTEGER NOT NULL DEFAULT 0;
CREATE TABLE model_updates (
  study_id          INTEGER NOT NULL REFERENCES studies(id),
  step              INTEGER NOT NULL,
  version           INTEGER NOT NULL,
  installed_unix_ms INTEGER NOT NULL,
  PRIMARY KEY (study_id, step)
);
)sql",
    // v7: each study's count of issued and of completed trials, kept by triggers on every insert, state
    // change and delete of a trial, so that an issue decision and the budget check read two columns
    // instead of counting the study's trials.
    R"sql(
ALTER TABLE studies ADD COLUMN issued_trials INTEGER NOT NULL DEFAULT 0;
ALTER TABLE studies ADD COLUMN completed_trials INTEGER NOT NULL DEFAULT 0;
UPDATE studies SET
  issued_trials = (SELECT COUNT(*) FROM trials WHERE study_id = studies.id AND state = 'issued'),
  completed_trials = (SELECT COUNT(*) FROM trials WHERE study_id = studies.id AND state = 'completed');
CREATE TRIGGER trials_counted_on_insert AFTER INSERT ON trials BEGIN
  UPDATE studies SET issued_trials = issued_trials + (NEW.state = 'issued'),
                     completed_trials = completed_trials + (NEW.state = 'completed')
  WHERE id = NEW.study_id;
END;
CREATE TRIGGER trials_counted_on_update AFTER UPDATE OF state, study_id ON trials BEGIN
  UPDATE studies SET issued_trials = issued_trials - (OLD.state = 'issued'),
                     completed_trials = completed_trials - (OLD.state = 'completed')
  WHERE id = OLD.study_id;
  UPDATE studies SET issued_trials = issued_trials + (NEW.state = 'issued'),
                     completed_trials = completed_trials + (NEW.state = 'completed')
  WHERE id = NEW.study_id;
END;
CREATE TRIGGER trials_counted_on_delete AFTER DELETE ON trials BEGIN
  UPDATE studies SET issued_trials = issued_trials - (OLD.state = 'issued'),
                     completed_trials = completed_trials - (OLD.state = 'completed')
  WHERE id = OLD.study_id;
END;
)sql",
    // v8: what a replay needs to compute an installed model update again besides its version (for ucl,
    // the catch-up the model worker did on results told while the update ran); '' for none.
    R"sql(
ALTER TABLE model_updates ADD COLUMN plan TEXT NOT NULL DEFAULT '';
)sql",
    // v9: ucl's algorithm.exploration, algorithm.horizon and algorithm.failed_arms settings. A study
    // stored before they existed ran the paper's index (exploration 1, horizon 0) and proposed failed arms
    // again ("retry"); it says so, so that its replay after a restart proposes what it proposed.
    R"sql(
UPDATE studies SET config_json = json_set(config_json, '$.algorithm.exploration', 1.0)
WHERE algorithm = 'ucl' AND json_valid(config_json)
  AND json_type(config_json, '$.algorithm') = 'object'
  AND json_type(config_json, '$.algorithm.exploration') IS NULL;
UPDATE studies SET config_json = json_set(config_json, '$.algorithm.horizon', 0)
WHERE algorithm = 'ucl' AND json_valid(config_json)
  AND json_type(config_json, '$.algorithm') = 'object'
  AND json_type(config_json, '$.algorithm.horizon') IS NULL;
UPDATE studies SET config_json = json_set(config_json, '$.algorithm.failed_arms', 'retry')
WHERE algorithm = 'ucl' AND json_valid(config_json)
  AND json_type(config_json, '$.algorithm') = 'object'
  AND json_type(config_json, '$.algorithm.failed_arms') IS NULL;
)sql",
    // v10: what a trial's energy_j measures, and the share of its feedback that arrived late.
    R"sql(
ALTER TABLE trials ADD COLUMN energy_source TEXT NOT NULL DEFAULT '';
ALTER TABLE trials ADD COLUMN late_feedback_fraction REAL;
)sql",
    // v11: where a trial's height spectrum came from, and an IMU trial's vertical acceleration (its
    // trace then has no heights: traces.z_m is empty).
    R"sql(
ALTER TABLE trials ADD COLUMN height_source TEXT NOT NULL DEFAULT 'mocap' CHECK (height_source IN ('mocap', 'imu'));
CREATE TABLE imu_traces (
  trial_id       INTEGER PRIMARY KEY REFERENCES trials(id),
  sample_rate_hz REAL NOT NULL,
  samples        INTEGER NOT NULL,
  t_s            BLOB NOT NULL,
  accel_z_mps2   BLOB NOT NULL
);
)sql",
    // v12: where a trial's speed came from, and the distance an operator measured for it.
    R"sql(
ALTER TABLE trials ADD COLUMN speed_source TEXT NOT NULL DEFAULT 'mocap'
  CHECK (speed_source IN ('mocap', 'odometry', 'operator'));
ALTER TABLE trials ADD COLUMN operator_distance_m REAL;
)sql",
};

inline constexpr const char* kOutboxMigrations[] = {
    R"sql(
CREATE TABLE outbox (
  trial_id         INTEGER PRIMARY KEY,
  agent_id         TEXT NOT NULL,
  study            TEXT NOT NULL,
  lease_token      INTEGER NOT NULL,
  outcome          TEXT NOT NULL CHECK (outcome IN ('completed', 'failed', 'aborted')),
  reason           TEXT NOT NULL,
  sample_rate_hz   REAL NOT NULL,
  t_s              BLOB NOT NULL,
  z_m              BLOB NOT NULL,
  x_m              BLOB NOT NULL,
  y_m              BLOB NOT NULL,
  energy_j         REAL,
  mass_kg          REAL NOT NULL,
  timing_jitter_s  REAL NOT NULL,
  created_unix_ms  INTEGER NOT NULL,
  sent_count       INTEGER NOT NULL DEFAULT 0,
  acked_unix_ms    INTEGER,
  accepted         INTEGER,
  ack_reason       TEXT
);
)sql",
    // v2: the outcome's energy source and late-feedback share.
    R"sql(
ALTER TABLE outbox ADD COLUMN energy_source TEXT NOT NULL DEFAULT '';
ALTER TABLE outbox ADD COLUMN late_feedback_fraction REAL;
)sql",
    // v3: an IMU trial's height source and vertical acceleration.
    R"sql(
ALTER TABLE outbox ADD COLUMN height_source TEXT NOT NULL DEFAULT 'mocap';
ALTER TABLE outbox ADD COLUMN imu_rate_hz REAL NOT NULL DEFAULT 0;
ALTER TABLE outbox ADD COLUMN imu_t_s BLOB NOT NULL DEFAULT x'';
ALTER TABLE outbox ADD COLUMN imu_accel_z BLOB NOT NULL DEFAULT x'';
)sql",
    // v4: the outcome's speed source and the operator's distance.
    R"sql(
ALTER TABLE outbox ADD COLUMN speed_source TEXT NOT NULL DEFAULT 'mocap';
ALTER TABLE outbox ADD COLUMN operator_distance_m REAL;
)sql",
};

}  // namespace gaitopt::storage::detail
