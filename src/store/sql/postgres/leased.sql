-- The job while lease ($1 job, $2 attempt, $3 worker) is its current attempt; row locked.
SELECT failed_attempts, max_attempts, cancel_requested, error FROM jobs
WHERE id = $1 AND attempts = $2 AND lease_owner = $3 AND status = 'running'
FOR UPDATE
