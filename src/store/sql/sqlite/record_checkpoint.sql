-- The checkpoint is bytes: a BLOB keeps its bytes in the column declared TEXT.
UPDATE jobs SET checkpoint = $4, progress = $5
WHERE id = $1 AND attempts = $2 AND lease_owner = $3 AND status = 'running'
RETURNING cancel_requested
