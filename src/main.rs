//! `rouleau`: the command-line front end. Argument parsing lives in `cli/`;
//! every piece of work is done by the library.
//!
//! Exit status: 0 success, 2 when the command failed or some inputs of a
//! batch failed (the others were written), 141 when standard
//! output was closed early (SIGPIPE, as for any Unix filter), 128 + N when
//! stopped by signal N (SIGINT, SIGTERM, SIGHUP) after removing the
//! temporary files of outputs being written (`docs/reliability.md`).

mod cli;

fn main() {
    restore_sigpipe();
    clean_up_on_signals();
    if let Err(err) = cli::run() {
        eprintln!("error: {err}");
        for cause in err.chain().skip(1) {
            eprintln!("  caused by: {cause}");
        }
        std::process::exit(2);
    }
}

/// Rust ignores SIGPIPE, so a closed stdout (`rouleau analyze --json | head`)
/// turns every `println!` into a panic. The default action ends the process
/// quietly with the conventional status (128 + 13), as `cat` or `grep` do.
fn restore_sigpipe() {
    // SAFETY: called first thing in `main`, before any other thread exists;
    // setting a signal's disposition to SIG_DFL has no other precondition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// On SIGINT, SIGTERM or SIGHUP, remove the temporary files of outputs
/// being written and exit with 128 + the signal's number.
fn clean_up_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            rouleau::io::atomic::remove_temp_files();
            std::process::exit(128 + sig);
        }
    });
}
