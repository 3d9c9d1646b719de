SELECT document FROM jobs WHERE id = $1 AND tenant = $2
