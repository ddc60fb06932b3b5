use clap::Parser;

// A sweep makes many short-lived small allocations per grid point (segments, modal
// weights, row buffers); mimalloc's thread-local free lists serve them faster than the
// system allocator, which took ~13% of a time-domain sweep.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let cli = respmap::cli::Cli::parse();
    respmap::cli::signals::install();
    if let Err(e) = respmap::cli::main_with(cli) {
        eprintln!("error: {}", e.chain());
        std::process::exit(e.exit_code());
    }
}
