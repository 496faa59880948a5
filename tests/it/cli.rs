//! The command line's own conventions: exit codes by kind (2 for a request that cannot be
//! carried out as given, 1 for a failure), `-q` and `-v`, and shell completions.

use crate::common::assets::{self, args};

fn head() -> std::path::PathBuf {
    assets::root().join("samples/head_10k.glb")
}

/// Runs morphmix and returns (exit code, stderr), asserting it did not panic.
fn run(args: &[&std::ffi::OsStr]) -> (Option<i32>, String) {
    let out = assets::morphmix(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    (out.status.code(), stderr)
}

#[test]
fn requests_that_cannot_be_carried_out_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run(&args!["preview", head(), "-o", dir.path().join("x.png")]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("needs --target"), "{err}");
    assert!(!dir.path().join("x.png").exists());

    let (code, err) = run(&args!["copy", head(), dir.path()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is a folder"), "{err}");

    let (code, err) = run(&args!["build", "--no-such-flag"]);
    assert_eq!(code, Some(2), "{err}");

    // A failure of the work itself is 1: a recipe that names an unknown target.
    let recipe = dir.path().join("r.yaml");
    std::fs::write(&recipe, "version: 1\ntargets:\n  - { name: x, regions: [ { region: { sphere: { center: [0, 0, 0], radius: 1 } }, target: jawOpne } ] }\n").unwrap();
    let (code, err) = run(&args!["check", recipe, "-i", head()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("jawOpen"), "the hint names the close target: {err}");
}

#[test]
fn quiet_keeps_errors_only_and_verbose_adds_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("everything.yaml");
    // A region that covers the whole head warns: there is no border to grow.
    std::fs::write(
        &recipe,
        "version: 1\nregions:\n  all: { box: { min: [-1, -1, -1], max: [1, 1, 1] } }\ntargets:\n  - { name: everything, regions: [ { region: all, target: jawOpen } ] }\n",
    )
    .unwrap();
    let out = dir.path().join("out.glb");
    let (code, normal) = run(&args!["build", recipe, "-i", head(), "-o", out]);
    assert_eq!(code, Some(0), "{normal}");
    assert!(normal.contains("added target \"everything\" to mesh 0 (1 region)"), "{normal}");
    assert!(normal.contains("warning:") && normal.contains("covers the whole mesh"), "{normal}");
    assert!(!normal.contains("selected"), "the report is for -v only: {normal}");

    let (code, quiet) = run(&args!["-q", "build", recipe, "-i", head(), "-o", out]);
    assert_eq!(code, Some(0), "{quiet}");
    assert_eq!(quiet, "", "-q prints nothing on success");

    let (code, verbose) = run(&args!["build", recipe, "-i", head(), "-o", out, "--verbose"]);
    assert_eq!(code, Some(0), "{verbose}");
    assert!(verbose.contains("region all") && verbose.contains("selected"), "{verbose}");

    // Errors are printed even with -q, without colour when stderr is not a terminal.
    let (code, err) = run(&args!["-q", "check", dir.path().join("missing.yaml"), "-i", head()]);
    assert_eq!(code, Some(1));
    assert!(err.starts_with("error: "), "{err}");
}

/// The subcommands `morphmix --help` lists (but `help`), each with the long flags its own
/// `--help` lists: what the completions must offer, read from the help rather than from
/// the scripts.
fn commands_and_flags() -> Vec<(String, Vec<String>)> {
    let help = assets::morphmix_ok(args!["--help"]);
    let listed = help.split("Commands:\n").nth(1).expect("a Commands section").split("\n\n").next().unwrap_or("");
    // "  name   description", with wrapped descriptions indented further.
    let commands: Vec<String> = listed
        .lines()
        .filter(|l| l.starts_with("  ") && !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&c| c != "help")
        .map(str::to_owned)
        .collect();
    assert!(commands.len() >= 10, "too few commands in the help: {commands:?}");
    commands
        .into_iter()
        .map(|command| {
            let help = assets::morphmix_ok(args![command, "--help"]);
            // "  -i, --input <INPUT>" or "      --replace"; descriptions are indented further.
            let flags: Vec<String> = help
                .lines()
                .filter_map(|l| {
                    l.strip_prefix("  -")
                        .and_then(|l| l.get(1..).and_then(|l| l.strip_prefix(", --")))
                        .or_else(|| l.strip_prefix("      --"))
                })
                .map(|l| l.split([' ', '=', '[']).next().unwrap_or("").to_owned())
                .collect();
            assert!(flags.iter().any(|f| f == "help"), "no flags read from `{command} --help`: {help}");
            (command, flags)
        })
        .collect()
}

/// Whether `text` holds `word` not followed by more of a flag's name.
fn has_word(text: &str, word: &str) -> bool {
    text.match_indices(word)
        .any(|(i, _)| !text[i + word.len()..].starts_with(|c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_'))
}

/// The part of `shell`'s completion script that completes `command`'s arguments, and
/// the text that offers `command` itself among the subcommands.
fn completion_of<'a>(shell: &str, script: &'a str, command: &str) -> (Option<std::borrow::Cow<'a, str>>, String) {
    let between = |start: &str, end: &str| -> Option<std::borrow::Cow<'a, str>> {
        let from = script.find(start)? + start.len();
        let to = from + script[from..].find(end)?;
        Some(script[from..to].into())
    };
    match shell {
        "bash" => (between(&format!("\n        morphmix__subcmd__{command})\n"), "\n"), format!("morphmix,{command})")),
        "zsh" => (between(&format!("({command})\n_arguments"), "\n;;\n"), format!("\n'{command}:")),
        "fish" => {
            let mark = format!("\"__fish_morphmix_using_subcommand {command}\"");
            let lines: Vec<&str> = script.lines().filter(|l| l.contains(&mark)).collect();
            ((!lines.is_empty()).then(|| lines.join("\n").into()), format!("-a \"{command}\""))
        }
        "powershell" => (
            between(&format!("'morphmix;{command}' {{"), "\n            break"),
            format!("[CompletionResult]::new('{command}', '{command}'"),
        ),
        "elvish" => (between(&format!("&'morphmix;{command}'= {{"), "\n        }"), format!("cand {command} '")),
        _ => unreachable!("{shell}"),
    }
}

#[test]
fn completions_offer_every_command_and_its_flags() {
    let commands = commands_and_flags();
    for shell in ["bash", "zsh", "fish", "powershell", "elvish"] {
        let script = assets::morphmix_ok(args!["completions", shell]);
        for (command, flags) in &commands {
            let (section, offered) = completion_of(shell, &script, command);
            assert!(script.contains(&offered), "{shell} completions do not offer {command} ({offered:?})");
            let section =
                section.unwrap_or_else(|| panic!("{shell} completions do not complete {command}'s arguments"));
            for flag in flags {
                let word = if shell == "fish" { format!("-l {flag}") } else { format!("--{flag}") };
                assert!(has_word(&section, &word), "{shell} completions of {command} lack {word}");
            }
        }
    }
    // The scripts parse, in each shell that is installed here.
    let dir = tempfile::tempdir().unwrap();
    for (shell, check) in [("bash", "-n"), ("zsh", "-n"), ("fish", "--no-execute")] {
        let path = dir.path().join(shell);
        std::fs::write(&path, assets::morphmix_ok(args!["completions", shell])).unwrap();
        match std::process::Command::new(shell).arg(check).arg(&path).output() {
            Ok(out) => assert!(out.status.success(), "{shell} {check}: {}", String::from_utf8_lossy(&out.stderr)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => eprintln!("{shell} is not installed: not checked"),
            Err(e) => panic!("{shell}: {e}"),
        }
    }
}
