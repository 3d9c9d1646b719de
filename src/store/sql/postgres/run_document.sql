SELECT kind, run_document::text AS run_document, layout::text AS layout
FROM jobs WHERE id = $1 AND tenant = $2
