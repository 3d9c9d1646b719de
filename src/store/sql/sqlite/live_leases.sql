SELECT COUNT(*) AS n FROM jobs WHERE status = 'running' AND lease_expires_at >= CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER)
