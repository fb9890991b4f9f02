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

-- Cohort: daily_summaries.activity_seconds as narrow rows (patient, day, activity, minutes),
-- kept in step by a trigger on every write of daily_summaries (the pipeline recomputes a day by
-- INSERT ... ON CONFLICT, UPDATE or DELETE + INSERT: all are mirrored). GetCohort then reads
-- plain float8 rows instead of expanding jsonb per patient-day.
CREATE TABLE daily_activity_minutes (
  patient_id text NOT NULL REFERENCES patients ON DELETE CASCADE,
  day        date NOT NULL,
  activity   text NOT NULL,
  minutes    float8 NOT NULL,
  PRIMARY KEY (day, activity, patient_id)
);
CREATE INDEX daily_activity_minutes_patient_idx ON daily_activity_minutes (patient_id, day);
-- Patients with a summary on a day (the cohort's n per day).
CREATE INDEX IF NOT EXISTS daily_summaries_day_idx ON daily_summaries (day, patient_id);

CREATE FUNCTION ambulo_daily_activity_minutes_sync() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  IF TG_OP IN ('UPDATE', 'DELETE') THEN
    DELETE FROM daily_activity_minutes WHERE patient_id = OLD.patient_id AND day = OLD.day;
  END IF;
  IF TG_OP IN ('INSERT', 'UPDATE') AND jsonb_typeof(NEW.activity_seconds) = 'object' THEN
    INSERT INTO daily_activity_minutes (patient_id, day, activity, minutes)
    SELECT NEW.patient_id, NEW.day, k.key, (k.value #>> '{}')::float8 / 60.0
    FROM jsonb_each(NEW.activity_seconds) k WHERE jsonb_typeof(k.value) = 'number';
  END IF;
  RETURN NULL;
END
$$;
CREATE TRIGGER daily_summaries_activity_minutes AFTER INSERT OR UPDATE OR DELETE ON daily_summaries
  FOR EACH ROW EXECUTE FUNCTION ambulo_daily_activity_minutes_sync();

-- percentile_cont(f) of a set of n values of which `sorted` (ascending, all >= 0) are the
-- non-zero ones and the other n - cardinality(sorted) are 0: the cohort's patients without the
-- activity that day count as 0 minutes. Same linear interpolation as percentile_cont.
CREATE FUNCTION ambulo_padded_percentile(sorted float8[], n bigint, f float8) RETURNS float8
LANGUAGE sql IMMUTABLE STRICT AS $$
  SELECT CASE WHEN n <= 0 THEN NULL ELSE
    (SELECT y_lo + (pos - lo) * (y_hi - y_lo) FROM (
       SELECT pos, lo,
              CASE WHEN lo < z THEN 0 ELSE sorted[lo - z + 1] END AS y_lo,
              CASE WHEN LEAST(lo + 1, n - 1) < z THEN 0
                   ELSE sorted[LEAST(lo + 1, n - 1) - z + 1] END AS y_hi
       FROM (SELECT f * (n - 1) AS pos, floor(f * (n - 1))::bigint AS lo,
                    n - cardinality(sorted) AS z) p) q)
  END
$$;
-- Rows written before this migration.
INSERT INTO daily_activity_minutes (patient_id, day, activity, minutes)
SELECT d.patient_id, d.day, k.key, (k.value #>> '{}')::float8 / 60.0
FROM daily_summaries d, jsonb_each(CASE WHEN jsonb_typeof(d.activity_seconds) = 'object'
                                        THEN d.activity_seconds ELSE '{}'::jsonb END) k
WHERE jsonb_typeof(k.value) = 'number';
