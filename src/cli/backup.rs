//! `beamopt backup`: a consistent copy of a SQLite database into one new file, while the
//! service may be running (`VACUUM INTO`). PostgreSQL is backed up with its own tools.

use std::path::PathBuf;

use beamopt::store::sqlite_file;

use super::serve::DatabaseArgs;

/// Arguments of `beamopt backup`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub database: DatabaseArgs,
    /// The new file to write (must not exist).
    pub destination: PathBuf,
}

pub fn run(args: Args) -> Result<(), String> {
    let url = &args.database.database_url;
    let Some(path) = url.strip_prefix("sqlite://").or_else(|| url.strip_prefix("sqlite:")) else {
        return Err(format!(
            "--database-url: backup copies SQLite files; back PostgreSQL up with pg_dump (got {})",
            url.split('@').next_back().unwrap_or(url)
        ));
    };
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("starting the async runtime: {e}"))?;
    runtime.block_on(sqlite_file::backup(path, &args.destination)).map_err(|e| e.to_string())?;
    eprintln!("backed up {path} into {}", args.destination.display());
    Ok(())
}
