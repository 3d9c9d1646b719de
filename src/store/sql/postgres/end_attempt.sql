UPDATE attempts SET ended_at = now(), outcome = $3
WHERE job_id = $1 AND attempt = $2 AND ended_at IS NULL
