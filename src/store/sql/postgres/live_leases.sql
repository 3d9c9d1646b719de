SELECT COUNT(*) AS n FROM jobs WHERE status = 'running' AND lease_expires_at >= now()
