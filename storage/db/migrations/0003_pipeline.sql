-- 0003_pipeline: what the pipeline worker writes besides the base result tables (issue 7).
--
-- Shared with the query API (fixed contract): alerts.evidence_start/evidence_end/state,
-- prescriptions, session_quality. Pipeline-only: jobs.result, models.schema_version,
-- alerts_session_kind_idx.

-- Alerts carry the interval of evidence that triggered them and a workflow state.
-- kind: 'immobility' | 'fall' | 'rehab_compliance'; detail: {"message": text, ...}.
ALTER TABLE alerts
  ADD COLUMN evidence_start timestamptz,
  ADD COLUMN evidence_end   timestamptz,
  ADD COLUMN state text NOT NULL DEFAULT 'open'
    CHECK (state IN ('open', 'acknowledged', 'closed'));
-- Reprocessing replaces a session's open alerts; the worker looks them up by session and kind.
CREATE INDEX alerts_session_kind_idx ON alerts (session_id, kind);

-- Rehab prescriptions: minutes of an activity per local day (rehab compliance alerts).
CREATE TABLE prescriptions (
  patient_id      text NOT NULL REFERENCES patients ON DELETE CASCADE,
  activity        text NOT NULL CHECK (activity <> ''),
  minutes_per_day float8 NOT NULL CHECK (minutes_per_day > 0),
  created_at      timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (patient_id, activity)
);

-- Data quality per stream of a session ('imu/<sensor>', 'wifi', 'audio', 'skeleton', 'hand').
CREATE TABLE session_quality (
  patient_id        text NOT NULL REFERENCES patients,
  session_id        uuid NOT NULL REFERENCES sessions ON DELETE CASCADE,
  stream            text NOT NULL,
  frames            bigint NOT NULL DEFAULT 0,
  nominal_rate_hz   float8,
  effective_rate_hz float8,
  gaps              integer NOT NULL DEFAULT 0,
  longest_gap_s     float8 NOT NULL DEFAULT 0,
  PRIMARY KEY (session_id, stream)
);
CREATE INDEX session_quality_patient_idx ON session_quality (patient_id);

-- The layout version of a model's payload (ambulo.v1.Model.schema_version), so that the worker
-- can hand the services exactly the Model message they were trained into.
ALTER TABLE models ADD COLUMN schema_version integer NOT NULL DEFAULT 0;

-- The per-step outcome of a job's last run (e.g. {"steps": {"context": {"status": "ok", ...}}}).
ALTER TABLE jobs ADD COLUMN result jsonb;

-- Wake idle workers: notify channel 'ambulo_jobs' (payload: the job kind) whenever a job becomes
-- queued (enqueued, retried or requeued). Delivered at commit; workers still poll as a fallback.
CREATE FUNCTION ambulo_jobs_notify() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  IF NEW.state = 'queued' THEN
    PERFORM pg_notify('ambulo_jobs', NEW.kind);
  END IF;
  RETURN NULL;
END
$$;
CREATE TRIGGER jobs_notify AFTER INSERT OR UPDATE OF state, run_after ON jobs
  FOR EACH ROW EXECUTE FUNCTION ambulo_jobs_notify();
