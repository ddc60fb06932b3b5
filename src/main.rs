use clap::Parser;

fn main() {
    let cli = respmap::cli::Cli::parse();
    if let Err(e) = respmap::cli::main_with(cli) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
