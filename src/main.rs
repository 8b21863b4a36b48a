mod cli;

fn main() {
    // Mesa's Vulkan drivers complain on stderr when XDG_RUNTIME_DIR is unset (a headless
    // machine): point it at the temporary folder. Safe: no other thread exists yet.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
    // Before any other thread starts: SIGINT/SIGTERM remove the temporary files and exit 130/143.
    cli::interrupt::install();
    std::process::exit(cli::main());
}
