UPDATE jobs SET cancel_requested = true WHERE id = $1
