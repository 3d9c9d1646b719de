//! Standard output of the subcommands. A closed pipe (`beamopt optimize … --json | head -c 10`)
//! ends the process quietly with success, as command-line tools do, instead of panicking as
//! `println!` would; any other write error is reported on stderr with a non-zero exit code.

use std::io::Write;

/// Writes one line to standard output (see the module comment for errors).
pub fn line(args: std::fmt::Arguments) {
    let mut stdout = std::io::stdout().lock();
    let written = stdout.write_fmt(args).and_then(|()| stdout.write_all(b"\n"));
    if let Err(error) = written.and_then(|()| stdout.flush()) {
        if error.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: writing to standard output: {error}");
        std::process::exit(1);
    }
}

/// `println!` that survives a closed pipe: see [`line`].
macro_rules! outln {
    () => {
        $crate::cli::output::line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::cli::output::line(format_args!($($arg)*))
    };
}
pub(crate) use outln;
