-- 0001_init: the foundation schema (issue 2, point 4).
--
-- Every table that grows with data carries patient_id in its key, so that it can later be
-- partitioned or sharded by patient. Times are timestamptz (UTC on the wire); offsets inside a
-- session are float8 seconds since sessions.start_time.

-- RFC 3339 UTC text of a timestamp ("2026-12-01T08:00:00Z", microseconds only when non-zero).
CREATE FUNCTION ambulo_rfc3339(ts timestamptz) RETURNS text
LANGUAGE sql STABLE STRICT AS $$
  SELECT to_char(ts AT TIME ZONE 'UTC', 'YYYY-MM-DD"T"HH24:MI:SS')
         || CASE WHEN date_part('microseconds', ts)::bigint % 1000000 <> 0
                 THEN to_char(ts AT TIME ZONE 'UTC', '.US') ELSE '' END
         || 'Z'
$$;

-- People and access ---------------------------------------------------------------------------

CREATE TABLE patients (
  patient_id  text PRIMARY KEY CHECK (patient_id <> ''),
  timezone    text NOT NULL DEFAULT 'UTC',
  pseudonym   text NOT NULL UNIQUE,
  created_at  timestamptz NOT NULL DEFAULT now()
);

CREATE TABLE studies (
  study_id    text PRIMARY KEY CHECK (study_id <> ''),
  name        text NOT NULL,
  description text NOT NULL DEFAULT '',
  created_at  timestamptz NOT NULL DEFAULT now()
);

CREATE TABLE study_patients (
  study_id    text NOT NULL REFERENCES studies ON DELETE CASCADE,
  patient_id  text NOT NULL REFERENCES patients ON DELETE CASCADE,
  enrolled_at timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (study_id, patient_id)
);
CREATE INDEX study_patients_patient_idx ON study_patients (patient_id);

-- token_hash = SHA-256 of the bearer token (32 random bytes, hex); the token itself is never
-- stored.
CREATE TABLE devices (
  device_id   text PRIMARY KEY CHECK (device_id <> ''),
  patient_id  text NOT NULL REFERENCES patients,
  token_hash  bytea NOT NULL UNIQUE CHECK (octet_length(token_hash) = 32),
  created_at  timestamptz NOT NULL DEFAULT now(),
  revoked_at  timestamptz
);
CREATE INDEX devices_patient_idx ON devices (patient_id);

CREATE TABLE users (
  user_id     bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  name        text NOT NULL,
  role        text NOT NULL CHECK (role IN ('admin', 'clinician', 'researcher')),
  token_hash  bytea NOT NULL UNIQUE CHECK (octet_length(token_hash) = 32),
  created_at  timestamptz NOT NULL DEFAULT now(),
  disabled_at timestamptz
);

CREATE TABLE user_studies (
  user_id     bigint NOT NULL REFERENCES users ON DELETE CASCADE,
  study_id    text NOT NULL REFERENCES studies ON DELETE CASCADE,
  PRIMARY KEY (user_id, study_id)
);
CREATE INDEX user_studies_study_idx ON user_studies (study_id);

-- Ingest ----------------------------------------------------------------------------------------

CREATE TABLE sessions (
  session_id   uuid PRIMARY KEY,
  patient_id   text NOT NULL REFERENCES patients,
  device_id    text NOT NULL REFERENCES devices,
  metadata     jsonb NOT NULL,
  start_time   timestamptz NOT NULL,
  state        text NOT NULL DEFAULT 'receiving' CHECK (state IN ('receiving', 'complete')),
  total_chunks bigint NOT NULL DEFAULT 0 CHECK (total_chunks >= 0),
  frames       bigint NOT NULL DEFAULT 0,
  bytes_stored bigint NOT NULL DEFAULT 0,
  created_at   timestamptz NOT NULL DEFAULT now(),
  completed_at timestamptz
);
CREATE INDEX sessions_patient_time_idx ON sessions (patient_id, start_time);
CREATE INDEX sessions_device_idx ON sessions (device_id);

-- One row per uploaded chunk; `data` is the chunk as encoded by storage/format/chunk_codec.h
-- (already zstd-compressed), so PostgreSQL must not compress it again: STORAGE EXTERNAL.
CREATE TABLE raw_chunks (
  patient_id     text NOT NULL,
  session_id     uuid NOT NULL REFERENCES sessions ON DELETE CASCADE,
  seq            bigint NOT NULL CHECK (seq >= 0),
  stream         text NOT NULL
                 CHECK (stream IN ('imu', 'wifi', 'audio', 'skeleton', 'hand', 'labels')),
  sensor_id      text NOT NULL DEFAULT '',
  t_start        float8 NOT NULL,
  t_end          float8 NOT NULL,
  n_frames       integer NOT NULL CHECK (n_frames >= 0),
  content_sha256 bytea NOT NULL CHECK (octet_length(content_sha256) = 32),
  data           bytea NOT NULL,
  created_at     timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (session_id, seq)
);
ALTER TABLE raw_chunks ALTER COLUMN data SET STORAGE EXTERNAL;
CREATE INDEX raw_chunks_patient_idx ON raw_chunks (patient_id, session_id);

-- Job queue -------------------------------------------------------------------------------------

CREATE TABLE jobs (
  job_id           bigserial PRIMARY KEY,
  kind             text NOT NULL,
  session_id       uuid REFERENCES sessions ON DELETE CASCADE,
  patient_id       text,
  payload          jsonb NOT NULL DEFAULT '{}',
  state            text NOT NULL DEFAULT 'queued'
                   CHECK (state IN ('queued', 'running', 'done', 'failed')),
  attempts         integer NOT NULL DEFAULT 0,
  max_attempts     integer NOT NULL DEFAULT 5 CHECK (max_attempts >= 1),
  run_after        timestamptz NOT NULL DEFAULT now(),
  lease_owner      text,
  lease_expires_at timestamptz,
  last_error       text,
  created_at       timestamptz NOT NULL DEFAULT now(),
  updated_at       timestamptz NOT NULL DEFAULT now()
);
CREATE INDEX jobs_state_run_after_idx ON jobs (state, run_after);
CREATE INDEX jobs_session_idx ON jobs (session_id);
-- A completed session is processed by exactly one 'process_session' job.
CREATE UNIQUE INDEX jobs_process_session_once ON jobs (session_id) WHERE kind = 'process_session';

-- Derived results (filled by the pipeline; later issues may add columns) --------------------

CREATE TABLE models (
  model_id        bigserial PRIMARY KEY,
  kind            text NOT NULL,
  version         text NOT NULL,
  payload         bytea NOT NULL,
  training_report jsonb NOT NULL DEFAULT '{}',
  created_at      timestamptz NOT NULL DEFAULT now(),
  active          boolean NOT NULL DEFAULT false,
  patient_id      text REFERENCES patients  -- NULL: the global model of this kind
);
CREATE UNIQUE INDEX models_version_idx ON models (kind, COALESCE(patient_id, ''), version);
CREATE UNIQUE INDEX models_one_active_idx ON models (kind, COALESCE(patient_id, '')) WHERE active;

CREATE TABLE context_segments (
  patient_id  text NOT NULL REFERENCES patients,
  session_id  uuid NOT NULL REFERENCES sessions ON DELETE CASCADE,
  start_time  timestamptz NOT NULL,
  end_time    timestamptz NOT NULL,
  context     text NOT NULL,
  confidence  real,
  model_id    bigint REFERENCES models,
  detail      jsonb NOT NULL DEFAULT '{}',
  created_at  timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (patient_id, start_time, session_id),
  CHECK (end_time >= start_time)
);
CREATE INDEX context_segments_session_idx ON context_segments (session_id);

CREATE TABLE activity_bouts (
  patient_id  text NOT NULL REFERENCES patients,
  session_id  uuid NOT NULL REFERENCES sessions ON DELETE CASCADE,
  start_time  timestamptz NOT NULL,
  end_time    timestamptz NOT NULL,
  activity    text NOT NULL,
  context     text,
  confidence  real,
  model_id    bigint REFERENCES models,
  detail      jsonb NOT NULL DEFAULT '{}',
  created_at  timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (patient_id, start_time, session_id),
  CHECK (end_time >= start_time)
);
CREATE INDEX activity_bouts_session_idx ON activity_bouts (session_id);
CREATE INDEX activity_bouts_patient_activity_idx ON activity_bouts (patient_id, activity, start_time);

-- One row per patient and local calendar day (in the patient's timezone).
CREATE TABLE daily_summaries (
  patient_id          text NOT NULL REFERENCES patients,
  day                 date NOT NULL,
  timezone            text NOT NULL,
  activity_seconds    jsonb NOT NULL DEFAULT '{}',  -- {"walking_normal": 1830.5, ...}
  context_seconds     jsonb NOT NULL DEFAULT '{}',  -- {"home": 30000, ...}
  recorded_seconds    float8 NOT NULL DEFAULT 0,
  longest_immobile_s  float8,
  sessions            integer NOT NULL DEFAULT 0,
  detail              jsonb NOT NULL DEFAULT '{}',
  updated_at          timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (patient_id, day)
);

-- Sensor misplacement calibration (chapter 4): v_correct = q ⊗ v_measured ⊗ q*.
CREATE TABLE calibrations (
  patient_id  text NOT NULL REFERENCES patients,
  session_id  uuid NOT NULL REFERENCES sessions ON DELETE CASCADE,
  sensor_id   text NOT NULL,
  valid_from  timestamptz NOT NULL,
  location    text NOT NULL,
  qw float8 NOT NULL, qx float8 NOT NULL, qy float8 NOT NULL, qz float8 NOT NULL,
  residual    float8,
  n_frames    integer,
  model_id    bigint REFERENCES models,
  detail      jsonb NOT NULL DEFAULT '{}',
  created_at  timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (patient_id, valid_from, sensor_id, session_id)
);
CREATE INDEX calibrations_session_idx ON calibrations (session_id);

-- Reconstructed trajectories (chapters 1 and 5); `data` is an encoded sample block.
CREATE TABLE trajectories (
  patient_id    text NOT NULL REFERENCES patients,
  session_id    uuid NOT NULL REFERENCES sessions ON DELETE CASCADE,
  sensor_id     text NOT NULL,
  start_time    timestamptz NOT NULL,
  end_time      timestamptz NOT NULL,
  method        text NOT NULL,
  n_samples     integer NOT NULL DEFAULT 0,
  path_length_m float8,
  data          bytea,
  detail        jsonb NOT NULL DEFAULT '{}',
  created_at    timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (patient_id, start_time, session_id, sensor_id, method),
  CHECK (end_time >= start_time)
);
ALTER TABLE trajectories ALTER COLUMN data SET STORAGE EXTERNAL;
CREATE INDEX trajectories_session_idx ON trajectories (session_id);

CREATE TABLE alerts (
  alert_id        bigserial,
  patient_id      text NOT NULL REFERENCES patients,
  at              timestamptz NOT NULL,
  kind            text NOT NULL,   -- e.g. 'fall', 'immobile', 'missed_exercise'
  severity        text NOT NULL DEFAULT 'warning' CHECK (severity IN ('info', 'warning', 'critical')),
  session_id      uuid REFERENCES sessions ON DELETE SET NULL,
  detail          jsonb NOT NULL DEFAULT '{}',
  acknowledged_at timestamptz,
  acknowledged_by text,
  created_at      timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (patient_id, at, alert_id)
);
CREATE INDEX alerts_open_idx ON alerts (at) WHERE acknowledged_at IS NULL;

CREATE TABLE audit_log (
  audit_id    bigserial PRIMARY KEY,
  at          timestamptz NOT NULL DEFAULT now(),
  actor       text NOT NULL,
  action      text NOT NULL,
  patient_id  text,
  detail      jsonb NOT NULL DEFAULT '{}'
);
CREATE INDEX audit_log_patient_idx ON audit_log (patient_id, at);
CREATE INDEX audit_log_at_idx ON audit_log (at);
