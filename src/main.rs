//! The `rescue-sim` command: parse arguments, validate into a typed scenario, call the library.

mod cli;

use std::process::ExitCode;

use clap::Parser;

#[global_allocator]
static ALLOC: cli::alloc::Counting = cli::alloc::Counting;

fn main() -> ExitCode {
    // Die quietly when the reader of stdout goes away (`rescue-sim plan | head`), as Unix tools
    // do, instead of panicking in `println!`.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to the default before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    // Every path returns here, so a Rerun recording stream is dropped (and its file
    // finished) before the process exits.
    match cli::dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", chain(&e));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes, `outer: inner: ...`, leaving out a cause whose text the message
/// already holds (library errors show their source in their own message, so `{:#}` would print
/// an OS error twice).
fn chain(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if msg.contains(&text) {
            continue;
        }
        if !msg.is_empty() {
            msg.push_str(": ");
        }
        msg.push_str(&text);
    }
    msg
}
