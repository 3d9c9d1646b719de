SELECT attempt, worker, started_at, ended_at, outcome FROM attempts WHERE job_id = $1 ORDER BY attempt
