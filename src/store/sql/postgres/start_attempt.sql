INSERT INTO attempts (job_id, attempt, worker, started_at) VALUES ($1, $2, $3, now())
