-- 0002_jobs_eligible_index: Claim() looks only at queued and running jobs, ordered by run_after;
-- done and failed jobs accumulate forever, so index just the live ones.
CREATE INDEX jobs_eligible_idx ON jobs (run_after, job_id) WHERE state IN ('queued', 'running');
