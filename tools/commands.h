/* The subcommands of `trex`; each is `int cmd_X(int argc, char **argv)`
 * with argv[0] the subcommand name, returning the exit status. */
#ifndef TREX_COMMANDS_H
#define TREX_COMMANDS_H

int cmd_gen(int argc, char **argv);
int cmd_convert(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_verify(int argc, char **argv);
int cmd_export(int argc, char **argv);
int cmd_probe(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_accuracy(int argc, char **argv);
int cmd_iobench(int, char **);
int cmd_play(int argc, char **argv);

#endif
