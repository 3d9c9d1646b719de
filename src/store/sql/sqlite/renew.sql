UPDATE jobs SET lease_expires_at = CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER) + CAST($4 * 1000 AS INTEGER)
WHERE id = $1 AND attempts = $2 AND lease_owner = $3 AND status = 'running'
RETURNING cancel_requested
