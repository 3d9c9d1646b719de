-- At start: what a previous process left running expires now (this process owns the file).
UPDATE jobs SET lease_expires_at = 0 WHERE status = 'running'
