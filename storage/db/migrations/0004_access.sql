-- 0004_access: the read side (issue 7, points 3 and 4): indexes that keep the query API's
-- statements on index range scans, the study of an audit entry, and the columns/tables of the
-- pipeline contract that the query API reads (created by 0003_pipeline; the IF NOT EXISTS forms
-- below are no-ops after it and only keep this file applicable on its own).

ALTER TABLE alerts ADD COLUMN IF NOT EXISTS evidence_start timestamptz;
ALTER TABLE alerts ADD COLUMN IF NOT EXISTS evidence_end timestamptz;
ALTER TABLE alerts ADD COLUMN IF NOT EXISTS state text NOT NULL DEFAULT 'open'
  CHECK (state IN ('open', 'acknowledged', 'closed'));

CREATE TABLE IF NOT EXISTS session_quality (
  patient_id        text NOT NULL,
  session_id        uuid NOT NULL REFERENCES sessions ON DELETE CASCADE,
  stream            text NOT NULL,
  frames            bigint NOT NULL DEFAULT 0,
  nominal_rate_hz   float8,
  effective_rate_hz float8,
  gaps              integer NOT NULL DEFAULT 0,
  longest_gap_s     float8,
  PRIMARY KEY (session_id, stream)
);

-- Timeline: bouts/segments overlapping [start, end) are found by a range scan of the primary key
-- (patient_id, start_time) from `start - longest duration of this patient`; the longest
-- duration is one backward probe of these indexes (exact, no extension needed).
CREATE INDEX IF NOT EXISTS activity_bouts_patient_duration_idx
  ON activity_bouts (patient_id, (end_time - start_time));
CREATE INDEX IF NOT EXISTS context_segments_patient_duration_idx
  ON context_segments (patient_id, (end_time - start_time));

-- ListPatients / ListAlerts: open alerts of a patient, newest first.
CREATE INDEX IF NOT EXISTS alerts_patient_state_idx ON alerts (patient_id, state, at DESC);
-- Last upload of a patient.
CREATE INDEX IF NOT EXISTS sessions_patient_created_idx ON sessions (patient_id, created_at DESC);
-- Researchers address patients by pseudonym (already UNIQUE, hence indexed).
-- Cohort: the study's patients (study_patients primary key) then daily_summaries (patient_id,
-- day) primary-key ranges.

-- Audit: which study a read was made under, and `ambulo audit --since` / per-actor listings.
ALTER TABLE audit_log ADD COLUMN IF NOT EXISTS study_id text;
CREATE INDEX IF NOT EXISTS audit_log_actor_idx ON audit_log (actor, at);
