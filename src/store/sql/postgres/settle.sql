-- Where an attempt left job $1: status, failures, error, result, finished ($6 = 1) or not. A
-- finished job is never resumed: its checkpoint goes.
UPDATE jobs
SET status = $2::text, failed_attempts = $3, error = $4::text, result = $5::text::json,
    finished_at = CASE WHEN $6::bigint = 1 THEN now() END,
    checkpoint = CASE WHEN $6::bigint = 1 THEN NULL ELSE checkpoint END, lease_owner = NULL, lease_expires_at = NULL
WHERE id = $1
