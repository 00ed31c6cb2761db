/* trex: git-style front end.  Each subcommand lives in its own file. */
#include "cli.h"
#include "commands.h"
#include "ranks.h"

#include <stdio.h>
#include <string.h>

static const struct {
    const char *name;
    int (*fn)(int, char **);
    const char *summary;
} commands[] = {
    {"gen", cmd_gen, "write a synthetic time-varying dataset into a brick store"},
    {"convert", cmd_convert, "turn raw, NRRD, NIfTI, NetCDF, HDF5 or VTK files into a brick store"},
    {"info", cmd_info, "describe a brick store"},
    {"verify", cmd_verify, "check every payload of a store against its checksum"},
    {"export", cmd_export, "write one step (or a box of it) back out (raw, NRRD, NIfTI, NetCDF, HDF5, VTK)"},
    {"probe", cmd_probe, "the value at a world position, for a step or a series"},
    {"render", cmd_render, "ray cast one step to a PNG"},
    {"play", cmd_play, "play a time series through the pipeline and name its bottleneck"},
    {"accuracy", cmd_accuracy, "error against the float64 reference versus run time"},
    {"iobench", cmd_iobench, "measure the read bandwidth of the streaming reader on a store"},
};

static void usage(FILE *f)
{
    fprintf(f, "usage: trex [--version] [--help] COMMAND [ARGS]\n\ncommands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-9s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\n'trex COMMAND --help' describes one command.\n");
}

static int run(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    const char *c = argv[1];
    if (!strcmp(c, "--version") || !strcmp(c, "version")) {
        printf("trex %s (brick store format %d)\n", TREX_VERSION_STRING, TREX_FORMAT_VERSION);
        return 0;
    }
    if (!strcmp(c, "--help") || !strcmp(c, "-h") || !strcmp(c, "help")) {
        usage(stdout);
        return 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(c, commands[i].name)) {
            if (ranks_size() > 1 && strcmp(c, "render") && strcmp(c, "play")) {
                /* the others would each do the whole job, into the same outputs */
                if (ranks_rank() == 0)
                    cli_error("'%s' does not run across MPI ranks (render and play do)", c);
                return 2;
            }
            cli_raise_nofile();
            return commands[i].fn(argc - 1, argv + 1);
        }
    cli_error("'%s' is not a trex command (see 'trex --help')", c);
    return 2;
}

int main(int argc, char **argv)
{
    ranks_init(&argc, &argv); /* under mpirun: MPI (tools/ranks.h) */
    int rc = run(argc, argv);
    ranks_finalize();
    /* What went to standard output must have arrived: a full disk, a closed
     * descriptor or a broken pipe is an error of the command, not silence. */
    if (cli_stdout_close() < 0 && rc == 0)
        rc = 1;
    /* Stopped by a signal (SIGINT, SIGTERM, SIGHUP): the shell's 128 + N
     * (the command has removed its temporaries).  A command that finished
     * its work before it saw the signal keeps its 0: its output is whole. */
    int sig = atomic_load(&cli_interrupted);
    return sig > 0 && rc != 0 ? 128 + sig : rc;
}
