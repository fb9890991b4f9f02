// The `ambulo` binary: all logic lives in ambulo_cli_lib (clients/cli.h).
#include "clients/cli.h"

int main(int argc, char** argv) { return ambulo::cli::Main(argc, argv); }
