SELECT kind, run_document, layout FROM jobs WHERE id = $1 AND tenant = $2
