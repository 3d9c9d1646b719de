UPDATE jobs SET checkpoint = $4, progress = $5::text::jsonb
WHERE id = $1 AND attempts = $2 AND lease_owner = $3 AND status = 'running'
RETURNING cancel_requested
