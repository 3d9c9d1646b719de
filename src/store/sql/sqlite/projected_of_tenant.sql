SELECT CAST(COALESCE(SUM(projected_bytes), 0) AS BIGINT) AS n FROM jobs WHERE tenant = $1
