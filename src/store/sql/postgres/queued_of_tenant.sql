SELECT COUNT(*) AS n FROM jobs WHERE tenant = $1 AND status = 'queued'
