UPDATE attempts SET ended_at = CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER), outcome = $3
WHERE job_id = $1 AND attempt = $2 AND ended_at IS NULL
