UPDATE jobs SET status = 'cancelled', finished_at = CAST(ROUND(unixepoch('subsec') * 1000) AS INTEGER) WHERE id = $1
