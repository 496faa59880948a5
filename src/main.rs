//! The `morphmix` command: parse the command line, run the library, report.
//!
//! Exit codes: 0 success, 1 failure (the message names the file, the place and a fix),
//! 2 usage error (from the argument parser, or a request that cannot be carried out as
//! given, such as an output that is the input).

mod cli;

use std::process::ExitCode;

use clap::Parser as _;

fn main() -> ExitCode {
    keep_freed_memory();
    report_sigbus();
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("{} {err}", cli::paint(cli::stderr_has_color(), "31", "error:"));
            ExitCode::from(cli::exit_code(&err))
        }
    }
}

/// Has glibc's allocator keep the memory a run frees. A build allocates and frees
/// buffers of megabytes phase after phase (decoded targets, the weld's columns, the node
/// graph, the new targets' bytes); by default glibc hands freed memory at the top of
/// each heap back to the kernel at once, and the next buffer is faulted in again page by
/// page. Keeping up to 256 MiB of it, and growing heaps 64 MiB at a time, reuses the
/// pages instead, at the same peak memory (docs/performance.md has the measurements).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // SAFETY: mallopt only sets the allocator's parameters, before any thread starts.
    unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}

/// Turns `SIGBUS` into exit 1 with a message. morphmix maps large inputs into memory; if
/// another program shrinks one meanwhile, the next read of a lost page raises `SIGBUS`,
/// which would otherwise end the run with no word of why.
#[cfg(unix)]
fn report_sigbus() {
    extern "C" fn on_sigbus(_: libc::c_int) {
        const MESSAGE: &[u8] = b"error: an input file shrank while morphmix was reading it (was it being \
            rewritten?)\n  hint: run again once it is complete, or pass --no-mmap to read inputs into memory\n";
        // SAFETY: write(2) and _exit(2) are async-signal-safe; nothing else runs here.
        unsafe {
            libc::write(2, MESSAGE.as_ptr().cast(), MESSAGE.len());
            libc::_exit(1);
        }
    }
    // SAFETY: the handler only calls async-signal-safe functions; the sigaction struct is
    // zeroed (no flags, empty mask) before the handler is set.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_sigbus as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(libc::SIGBUS, &action, std::ptr::null_mut());
    }
}

#[cfg(not(unix))]
fn report_sigbus() {}
