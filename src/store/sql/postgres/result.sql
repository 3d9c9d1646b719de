SELECT result::text AS result FROM jobs WHERE id = $1 AND tenant = $2
