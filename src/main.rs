//! The `drape` command line: garments, hang, generate, preview, train, select, eval,
//! recognize, demo (one file each under `cli/`).

mod cli;

use clap::Parser;
use clap::error::ErrorKind;

/// Mesa's software renderers (llvmpipe, lavapipe) print "XDG_RUNTIME_DIR is invalid or not set"
/// once per adapter probe when the variable is unset, as on a headless batch machine; with one
/// probe per worker thread that noise buried the progress output of `drape generate`. An unset
/// variable is pointed at a private (0700) directory under the temporary directory, the way a
/// desktop login would provide one; a set variable is left alone.
fn provide_runtime_dir() {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let Ok(uid) = std::fs::metadata("/proc/self").map(|m| m.uid()) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("drape-runtime-{uid}"));
    let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    // Only a directory this user owns and nobody else can enter qualifies (what Mesa checks).
    let ok = std::fs::symlink_metadata(&dir)
        .map(|m| m.is_dir() && m.uid() == uid && m.mode() & 0o077 == 0)
        .unwrap_or(false);
    if ok {
        // SAFETY: called first thing in `main`, before any thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

/// A reader that closes the pipe early (`drape garments | head -1`) ends the command quietly,
/// as it ends `ls`: Rust starts programs with SIGPIPE ignored, so the failed write would make
/// `println!` panic with a backtrace instead.
fn restore_sigpipe() {
    // SAFETY: called first thing in `main`, before any thread exists; SIG_DFL is a valid
    // disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() {
    restore_sigpipe();
    provide_runtime_dir();
    let cli = match cli::Cli::try_parse() {
        Ok(c) => c,
        // A refused value exits 1 like every other refused input (a file, a configuration
        // field); a malformed command line keeps clap's 2, help and version their 0.
        Err(e)
            if matches!(
                e.kind(),
                ErrorKind::ValueValidation | ErrorKind::InvalidValue
            ) =>
        {
            let _ = e.print();
            std::process::exit(1);
        }
        Err(e) => e.exit(),
    };
    if let Err(e) = cli::run(cli) {
        let mut printed = e.to_string();
        eprintln!("error: {printed}");
        let mut src = e.source();
        while let Some(s) = src {
            // Most errors already end with their cause (`path: No such file or directory`):
            // a cause the message holds is not printed a second time.
            let cause = s.to_string();
            if !printed.contains(&cause) {
                eprintln!("  caused by: {cause}");
                printed += &cause;
            }
            src = s.source();
        }
        std::process::exit(1);
    }
}
