SELECT COUNT(*) AS n FROM _sqlx_migrations WHERE success
