//! `rouleau`: the command-line front end. Argument parsing lives in `cli/`;
//! every piece of work is done by the library.

mod cli;

fn main() {
    if let Err(err) = cli::run() {
        eprintln!("error: {err}");
        for cause in err.chain().skip(1) {
            eprintln!("  caused by: {cause}");
        }
        std::process::exit(2);
    }
}
