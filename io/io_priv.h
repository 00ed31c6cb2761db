/* Internals of the io module shared between its files. */
#ifndef TREX_IO_PRIV_H
#define TREX_IO_PRIV_H

#include "format.h"
#include "trex_io.h"

#include <fcntl.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

int trex_mul_u64(uint64_t *out, uint64_t a, uint64_t b);

static inline void trex_put_le32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}
static inline void trex_put_le64(unsigned char *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}
static inline uint32_t trex_get_le32(const unsigned char *p)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v |= (uint32_t)p[i] << (8 * i);
    return v;
}
static inline uint64_t trex_get_le64(const unsigned char *p)
{
    uint64_t v = 0;
    for (int i = 0; i < 8; i++)
        v |= (uint64_t)p[i] << (8 * i);
    return v;
}

/* "a/b"; malloc'd. */
char *trex_path_join(const char *a, const char *b);
/* Where brick b of the store at store_dir lives given its stripe dir. */
char *trex_brick_file_path(const char *store_dir, const char *stripe, uint32_t brick);
/* The content hash that identifies a store: of its index bytes and its
 * manifest with store-id 0. */
uint64_t trex_store_id(const void *index, size_t index_len, const struct trex_manifest *m);

/* The manifest and index of the store at dir, checked against each other
 * (store id); brick files are not opened.  *recs: steps * nbricks. */
int trex_store_load_meta(const char *dir, struct trex_manifest *m,
                         struct trex_brick_rec **recs, struct trex_err *e);

/* ---- the directory transaction (txn.c) ------------------------------ */
/* Is n "." or ".."? */
int trex_dot_name(const char *n);
/* Split "a/b/c/" into parent "a/b" and base "c" (malloc'd). */
int trex_split_path(const char *path, char **parent, char **base);
/* The exact files and directories a store consists of (directories
 * deepest first, the store directory last). */
struct trex_owned {
    char **file;
    size_t nfile;
    char **dir;
    size_t ndir;
};
/* Claims what is at dir: an empty directory, or a trex store (manifest and
 * index agree) whose directories hold nothing but its own files.  Else an
 * error naming the first foreign file, or saying it is not a store. */
int trex_owned_claim(const char *dir, struct trex_owned *o, struct trex_err *e);
/* 0 if this process may remove every file and directory of o but the top
 * one; else an error naming `what` and the directory that refuses. */
int trex_owned_removable(const struct trex_owned *o, const char *what, struct trex_err *e);
/* Unlinks the files, then rmdirs the directories (never a non-empty one). */
int trex_owned_remove(const struct trex_owned *o, struct trex_err *e);
void trex_owned_free(struct trex_owned *o);
/* Removes a temporary tree by the names the writer gives its files. */
void trex_tmp_remove(const char *dir);
/* Removes leftovers of dead writers of BASE in parent (".BASE.tmp-PID",
 * ".BASE.sK-T.tmp-PID", and the ".old-PID" of earlier versions). */
void trex_clean_stale(const char *parent, const char *base);
/* The commit of a written store: its temporary directory `tmp` (beside
 * `final`, in `parent`) and its outside stripes' temporaries become the
 * store at `final` (docs/FORMAT.md, "How a store is written").  Sets
 * `renamed` per stripe and `committed` once the new store is in place,
 * also when the removal of a replaced one fails (then an error). */
struct trex_txn_stripe {
    const char *tmp, *final;
    int renamed;
};
struct trex_txn {
    const char *parent, *tmp, *final;
    int force;
    struct trex_txn_stripe *stripe;
    uint32_t nstripes;
    int committed;
};
int trex_txn_switch(struct trex_txn *t, struct trex_err *e);
/* fsync of a directory (its entries); errors ignored */
void trex_fsync_dir(const char *p);
/* Test hook: TREX_TEST_STOP_AT=STEP stops the process at that step of
 * the commit (commit, stripes, switch, done). */
void trex_txn_stop_at(const char *step);
/* n values of type st (byte-swapped when swap) at the start of buf become
 * type `out` (f32 or f64, no narrower than st) in place, the missing ones
 * (trex_missing) NaN. */
void trex_missing_expand(const struct trex_missing *m, enum trex_dtype st, int swap, void *buf,
                         size_t n, enum trex_dtype out);

/* A file name given inside `file` (a detached NRRD's data file, a .pvd's
 * DataSet): `name` itself if absolute or `file` has no folder, else
 * relative to `file`'s folder.  malloc'd; NULL when out of memory. */
char *trex_path_beside(const char *file, const char *name);

/* An exclusive flock on a directory (a file descriptor) and its release. */
int trex_dir_lock(const char *dir);
void trex_dir_unlock(int fd);

#endif
