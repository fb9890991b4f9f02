-- 0004_access: the read side (issue 7, points 3 and 4): indexes that keep the query API's
-- statements on index range scans, and the study an audit entry was read under. The tables and
-- columns of the pipeline contract that the query API reads come from 0003_pipeline.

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
