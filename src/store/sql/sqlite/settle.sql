-- Where an attempt left job $1: status, failures, error, result, finished ($6 = 1) or not. A
-- finished job is never resumed: its checkpoint goes.
UPDATE jobs
SET status = $2, failed_attempts = $3, error = $4, result = $5,
    finished_at = CASE WHEN $6 = 1 THEN CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER) END,
    checkpoint = CASE WHEN $6 = 1 THEN NULL ELSE checkpoint END, lease_owner = NULL, lease_expires_at = NULL
WHERE id = $1
