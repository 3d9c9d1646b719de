UPDATE jobs SET lease_expires_at = now() + make_interval(secs => $4)
WHERE id = $1 AND attempts = $2 AND lease_owner = $3 AND status = 'running'
RETURNING cancel_requested
