/* The directory transaction of a store write: what a store consists of,
 * removing exactly that, the leftovers of killed runs, and the atomic
 * switch into place at commit (trex_txn_switch).
 *
 * Nothing here removes a tree wholesale.  A store is "claimed" by reading
 * its manifest and index: that gives the exact list of files it consists
 * of (manifest, index, one brick file per brick in the stripe the manifest
 * names for it) and of the directories that hold them.  Any other entry in
 * those directories is foreign, and a directory with a foreign entry is
 * never replaced.  Removal unlinks the listed files and rmdirs the listed
 * directories, so even a file that appears during removal survives (its
 * directory is then left, not emptied).  Temporaries are removed the same
 * way, by the names the writer gives its files. */
#include "io_priv.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>

static int push(char ***v, size_t *n, char *s)
{
    if (!s)
        return -ENOMEM;
    char **nv = realloc(*v, (*n + 1) * sizeof **v);
    if (!nv) {
        free(s);
        return -ENOMEM;
    }
    nv[(*n)++] = s;
    *v = nv;
    return 0;
}

void trex_owned_free(struct trex_owned *o)
{
    for (size_t i = 0; i < o->nfile; i++)
        free(o->file[i]);
    for (size_t i = 0; i < o->ndir; i++)
        free(o->dir[i]);
    free(o->file);
    free(o->dir);
    memset(o, 0, sizeof *o);
}

/* "%08u.brick" with the number in *b. */
static int brick_name(const char *n, uint32_t *b)
{
    if (strlen(n) != 14 || strcmp(n + 8, ".brick"))
        return 0;
    uint32_t v = 0;
    for (int i = 0; i < 8; i++) {
        if (n[i] < '0' || n[i] > '9')
            return 0;
        v = v * 10 + (uint32_t)(n[i] - '0');
    }
    *b = v;
    return 1;
}

int trex_dot_name(const char *n) { return !strcmp(n, ".") || !strcmp(n, ".."); }

/* The names of dir's entries, sorted (so "the first foreign file" is the
 * same every time); NULL-terminated, malloc'd. */
static int list_dir(const char *dir, char ***out, size_t *n)
{
    *out = NULL;
    *n = 0;
    DIR *d = opendir(dir);
    if (!d)
        return -errno;
    struct dirent *de;
    int r = 0;
    errno = 0;
    while ((de = readdir(d)))
        if (!trex_dot_name(de->d_name) && (r = push(out, n, strdup(de->d_name))) < 0)
            break;
    if (!r && errno)
        r = -errno;
    closedir(d);
    if (r < 0) {
        for (size_t i = 0; i < *n; i++)
            free((*out)[i]);
        free(*out);
        *out = NULL;
        *n = 0;
        return r;
    }
    for (size_t i = 1; i < *n; i++) /* insertion sort: directories are small */
        for (size_t j = i; j > 0 && strcmp((*out)[j - 1], (*out)[j]) > 0; j--) {
            char *t = (*out)[j];
            (*out)[j] = (*out)[j - 1];
            (*out)[j - 1] = t;
        }
    return 0;
}

static void free_list(char **v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        free(v[i]);
    free(v);
}

static int is_reg(const char *p)
{
    struct stat st;
    return lstat(p, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_dir(const char *p)
{
    struct stat st;
    return lstat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int foreign(struct trex_err *e, const char *dir, const char *name, const char *store)
{
    return trex_err_set(e, -ENOTEMPTY, "%s/%s: not written by trex; refusing to replace %s",
                        dir, name, store);
}

/* Stripe k's directory of the store at dir (malloc'd).  A relative stripe
 * must be one plain name inside the store. */
static char *stripe_dir(const char *dir, const char *stripe)
{
    if (stripe[0] == '/')
        return strdup(stripe);
    if (!stripe[0] || strchr(stripe, '/') || trex_dot_name(stripe))
        return NULL;
    return trex_path_join(dir, stripe);
}

int trex_owned_claim(const char *dir, struct trex_owned *o, struct trex_err *e)
{
    memset(o, 0, sizeof *o);
    struct stat st;
    if (lstat(dir, &st) < 0)
        return trex_err_set(e, -errno, "%s: %s", dir, strerror(errno));
    if (!S_ISDIR(st.st_mode))
        return trex_err_set(e, -EEXIST,
                            "%s: exists and is not a trex store (%s); refusing to replace it",
                            dir, S_ISLNK(st.st_mode) ? "a symbolic link"
                                 : S_ISREG(st.st_mode) ? "a regular file"
                                                       : "not a directory");
    char **top = NULL;
    size_t ntop = 0;
    int r = list_dir(dir, &top, &ntop);
    if (r < 0)
        return trex_err_set(e, r, "%s: cannot list: %s", dir, strerror(-r));
    if (ntop == 0) { /* an empty directory: nothing in it to lose */
        free(top);
        r = push(&o->dir, &o->ndir, strdup(dir));
        return r < 0 ? trex_err_set(e, r, "%s: out of memory", dir) : 0;
    }
    char *mp = trex_path_join(dir, "manifest");
    int has_manifest = mp && is_reg(mp);
    free(mp);
    if (!has_manifest) { /* not a store at all: name what is in it */
        r = trex_err_set(e, -EEXIST,
                         "%s/%s: not written by trex (%s is not a trex store); refusing to "
                         "replace it",
                         dir, top[0], dir);
        free_list(top, ntop);
        return r;
    }
    struct trex_manifest m;
    struct trex_brick_rec *recs = NULL;
    struct trex_err me;
    r = trex_store_load_meta(dir, &m, &recs, &me);
    free(recs);
    if (r < 0) {
        free_list(top, ntop);
        return trex_err_set(e, -EEXIST,
                            "%s: exists and is not a trex store (%s); refusing to replace it",
                            dir, me.msg);
    }
    uint32_t S = m.nstripes, nb = m.geom.nbricks;
    char *sd[TREX_MAX_STRIPES] = {0};
    for (uint32_t k = 0; k < S && r == 0; k++)
        if (!(sd[k] = stripe_dir(dir, m.stripe[k])))
            r = trex_err_set(e, -EEXIST,
                             "%s: its manifest names stripe '%s', which is not a directory "
                             "inside it; refusing to replace it",
                             dir, m.stripe[k]);
    /* The store directory: manifest, index and its inside stripes only. */
    for (size_t i = 0; i < ntop && r == 0; i++) {
        const char *n = top[i];
        char *p = trex_path_join(dir, n);
        int ok = (!strcmp(n, "manifest") || !strcmp(n, "index")) && is_reg(p);
        for (uint32_t k = 0; k < S && !ok; k++)
            ok = m.stripe[k][0] != '/' && !strcmp(m.stripe[k], n) && is_dir(p);
        free(p);
        if (!ok)
            r = foreign(e, dir, n, dir);
    }
    free_list(top, ntop);
    /* Each stripe directory: that stripe's brick files only. */
    for (uint32_t k = 0; k < S && r == 0; k++) {
        int dup = 0;
        for (uint32_t j = 0; j < k; j++)
            dup |= !strcmp(sd[j], sd[k]);
        if (dup) {
            r = trex_err_set(e, -EEXIST,
                             "%s: its manifest names stripe '%s' twice; refusing to replace it",
                             dir, m.stripe[k]);
            break;
        }
        char **ent = NULL;
        size_t nent = 0;
        int lr = list_dir(sd[k], &ent, &nent);
        if (lr == -ENOENT && m.stripe[k][0] == '/')
            continue; /* an external stripe that is gone: nothing to remove */
        if (lr < 0) {
            r = trex_err_set(e, lr, "%s: cannot list: %s", sd[k], strerror(-lr));
            break;
        }
        for (size_t i = 0; i < nent && r == 0; i++) {
            uint32_t b;
            char *p = trex_path_join(sd[k], ent[i]);
            if (!p)
                r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
            else if (brick_name(ent[i], &b) && b < nb && b % S == k && is_reg(p))
                r = push(&o->file, &o->nfile, p) < 0
                        ? trex_err_set(e, -ENOMEM, "%s: out of memory", dir)
                        : 0;
            else {
                free(p);
                r = foreign(e, sd[k], ent[i], dir);
            }
        }
        free_list(ent, nent);
        if (r == 0 && push(&o->dir, &o->ndir, strdup(sd[k])) < 0)
            r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
    }
    for (uint32_t k = 0; k < S; k++)
        free(sd[k]);
    trex_manifest_free(&m);
    if (r == 0 && (push(&o->file, &o->nfile, trex_path_join(dir, "index")) < 0 ||
                   push(&o->file, &o->nfile, trex_path_join(dir, "manifest")) < 0 ||
                   push(&o->dir, &o->ndir, strdup(dir)) < 0))
        r = trex_err_set(e, -ENOMEM, "%s: out of memory", dir);
    if (r < 0)
        trex_owned_free(o);
    return r;
}

/* The directory p lives in (malloc'd). */
static char *parent_of(const char *p)
{
    char *parent, *base;
    if (trex_split_path(p, &parent, &base) < 0)
        return NULL;
    free(base);
    return parent;
}

int trex_owned_removable(const struct trex_owned *o, const char *what, struct trex_err *e)
{
    /* Unlinking a file needs write access to its directory; so does
     * removing a directory from its parent.  access() also sees an
     * immutable directory, for root too. */
    for (size_t i = 0; i < o->nfile + o->ndir; i++) {
        const char *p = i < o->nfile ? o->file[i] : o->dir[i - o->nfile];
        if (i >= o->nfile && i + 1 == o->nfile + o->ndir)
            break; /* the top directory is moved by rename, checked there */
        char *d = parent_of(p);
        if (!d)
            return trex_err_set(e, -ENOMEM, "%s: out of memory", p);
        int r = access(d, W_OK | X_OK) < 0 ? -errno : 0;
        if (r < 0)
            trex_err_set(e, r, "%s: cannot remove %s: %s: %s", what, p, d, strerror(-r));
        free(d);
        if (r < 0)
            return r;
    }
    return 0;
}

int trex_owned_remove(const struct trex_owned *o, struct trex_err *e)
{
    int r = 0;
    for (size_t i = 0; i < o->nfile; i++)
        if (unlink(o->file[i]) < 0 && errno != ENOENT && r == 0)
            r = trex_err_set(e, -errno, "%s: cannot remove: %s", o->file[i], strerror(errno));
    for (size_t i = 0; i < o->ndir; i++)
        if (rmdir(o->dir[i]) < 0 && errno != ENOENT && r == 0)
            r = trex_err_set(e, -errno, "%s: cannot remove: %s%s", o->dir[i],
                             strerror(errno),
                             errno == ENOTEMPTY ? " (it holds files trex did not write; left "
                                                  "as it is)"
                                                : "");
    return r;
}

int trex_store_remove(const char *dir, struct trex_err *e)
{
    struct trex_owned o;
    int r = trex_owned_claim(dir, &o, e);
    if (r < 0)
        return r;
    if ((r = trex_owned_removable(&o, dir, e)) == 0)
        r = trex_owned_remove(&o, e);
    trex_owned_free(&o);
    return r;
}

/* A temporary tree the writer made: its files have the names the writer
 * gives them (manifest, index, sN/ of brick files, or brick files for an
 * outside stripe).  Anything else stays, and so does its directory. */
void trex_tmp_remove(const char *dir)
{
    char **ent = NULL;
    size_t n = 0;
    if (!dir || list_dir(dir, &ent, &n) < 0)
        return;
    for (size_t i = 0; i < n; i++) {
        uint32_t b;
        char *p = trex_path_join(dir, ent[i]);
        if (!p)
            continue;
        if ((brick_name(ent[i], &b) || !strcmp(ent[i], "manifest") ||
             !strcmp(ent[i], "index")) &&
            is_reg(p))
            unlink(p);
        else if (ent[i][0] == 's' && ent[i][1] >= '0' && ent[i][1] <= '9' && is_dir(p))
            trex_tmp_remove(p);
        free(p);
    }
    free_list(ent, n);
    rmdir(dir);
}

/* ".BASE<rest>.tmp-PID" or ".BASE<rest>.old-PID" of a PID that no longer
 * runs, where rest is "" or ".sK..." (a stripe). */
static int stale_name(const char *n, const char *base)
{
    size_t bl = strlen(base);
    if (n[0] != '.' || strncmp(n + 1, base, bl))
        return 0;
    const char *t = n + 1 + bl;
    if (strncmp(t, ".tmp-", 5) && strncmp(t, ".old-", 5)) {
        if (strncmp(t, ".s", 2) || t[2] < '0' || t[2] > '9')
            return 0;
        const char *a = strstr(t, ".tmp-"), *o = strstr(t, ".old-");
        t = a ? a : o;
        if (!t)
            return 0;
    }
    char *end;
    errno = 0;
    long pid = strtol(t + 5, &end, 10);
    if (*end || errno || pid <= 0 || pid > INT_MAX || pid == getpid())
        return 0;
    return kill((pid_t)pid, 0) < 0 && errno == ESRCH;
}

void trex_clean_stale(const char *parent, const char *base)
{
    char **ent = NULL;
    size_t n = 0;
    if (list_dir(parent, &ent, &n) < 0)
        return;
    for (size_t i = 0; i < n; i++) {
        if (!stale_name(ent[i], base))
            continue;
        char *p = trex_path_join(parent, ent[i]);
        if (!p || !is_dir(p)) {
            free(p);
            continue;
        }
        /* A leftover with a whole manifest and index is a store (the new
         * one of a run killed before its switch, or the old one of a run
         * killed after it): remove it with its outside stripes. */
        struct trex_owned o;
        struct trex_err ignore;
        if (trex_owned_claim(p, &o, &ignore) == 0) {
            trex_owned_remove(&o, &ignore);
            trex_owned_free(&o);
        } else {
            trex_tmp_remove(p);
        }
        free(p);
    }
    free_list(ent, n);
}

int trex_split_path(const char *path, char **parent, char **base)
{
    size_t n = strlen(path);
    while (n > 1 && path[n - 1] == '/')
        n--;
    size_t i = n;
    while (i > 0 && path[i - 1] != '/')
        i--;
    *base = strndup(path + i, n - i);
    *parent = i == 0 ? strdup(".") : i == 1 ? strdup("/") : strndup(path, i - 1);
    if (!*base || !*parent) {
        free(*base);
        free(*parent);
        *base = *parent = NULL;
        return -ENOMEM;
    }
    return 0;
}

int trex_dir_lock(const char *dir)
{
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0)
        return -errno;
    while (flock(fd, LOCK_EX) < 0)
        if (errno != EINTR) {
            int r = -errno;
            close(fd);
            return r;
        }
    return fd;
}

void trex_dir_unlock(int fd)
{
    if (fd >= 0)
        close(fd); /* releases the lock */
}

void trex_fsync_dir(const char *p)
{
    int fd = open(p, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
}

/* Test hook: TREX_TEST_STOP_AT=STEP stops the process (SIGSTOP) when the
 * commit reaches STEP, so a test can look at the path, kill it there, or
 * let it go on.  Steps: commit (before anything is renamed), stripes (the
 * outside stripes are in place, the store directory not yet), switch (the
 * new store is in place, the old one not yet removed), done. */
void trex_txn_stop_at(const char *step)
{
    const char *want = getenv("TREX_TEST_STOP_AT");
    if (want && !strcmp(want, step))
        raise(SIGSTOP);
}

/* Puts the finished store at its path, atomically: a path that holds
 * nothing gets it with RENAME_NOREPLACE, so anything that appeared there
 * during the run (a user's directory, another writer's store) is never
 * overwritten; with force, a trex store there is swapped with the new one
 * by RENAME_EXCHANGE and then removed file by file from the temporary
 * name.  At every instant the path holds the old store or the new one,
 * whole.  Writers of one directory take turns (flock on it), so two
 * forced writers cannot interleave their checks and switches. */
int trex_txn_switch(struct trex_txn *w, struct trex_err *e)
{
    int lk = trex_dir_lock(w->parent);
    if (lk < 0)
        return trex_err_set(e, lk, "%s: cannot lock its directory %s: %s", w->final,
                            w->parent, strerror(-lk));
    int r = 0;
    for (uint32_t i = 0; i < w->nstripes && r == 0; i++) {
        struct trex_txn_stripe *s = &w->stripe[i];
        if (renameat2(AT_FDCWD, s->tmp, AT_FDCWD, s->final, RENAME_NOREPLACE) < 0)
            r = trex_err_set(e, -errno, "%s: cannot rename into place: %s", s->final,
                             strerror(errno));
        else
            s->renamed = 1;
    }
    if (r == 0)
        trex_txn_stop_at("stripes");
    if (r == 0 && renameat2(AT_FDCWD, w->tmp, AT_FDCWD, w->final, RENAME_NOREPLACE) == 0) {
        w->committed = 1;
        trex_fsync_dir(w->parent);
        trex_txn_stop_at("switch");
    } else if (r == 0 && errno != EEXIST && errno != ENOTEMPTY) {
        r = trex_err_set(e, -errno, "%s: cannot rename into place: %s", w->final,
                         strerror(errno));
    } else if (r == 0 && !w->force) {
        r = trex_err_set(e, -EEXIST,
                         "%s: appeared while this run was writing it; left as it is, nothing "
                         "written (use --force to replace a trex store)",
                         w->final);
    } else if (r == 0) {
        struct trex_owned old;
        r = trex_owned_claim(w->final, &old, e);
        if (r == 0) {
            r = trex_owned_removable(&old, "the old store", e);
            trex_owned_free(&old);
        }
        if (r == 0 && renameat2(AT_FDCWD, w->tmp, AT_FDCWD, w->final, RENAME_EXCHANGE) < 0)
            r = trex_err_set(e, -errno, "%s: cannot swap the new store in: %s", w->final,
                             strerror(errno));
        if (r == 0) {
            /* The old store is now at w->tmp.  Claim it again there: what
             * was swapped out is what gets removed, nothing else. */
            trex_fsync_dir(w->parent);
            trex_txn_stop_at("switch");
            r = trex_owned_claim(w->tmp, &old, e);
            if (r < 0) {
                if (renameat2(AT_FDCWD, w->tmp, AT_FDCWD, w->final, RENAME_EXCHANGE) == 0)
                    trex_fsync_dir(w->parent);
                else /* cannot happen short of a vanished directory */
                    w->committed = 1;
            } else {
                w->committed = 1;
                r = trex_owned_remove(&old, e);
                trex_owned_free(&old);
                if (r < 0) {
                    char why[sizeof e->msg];
                    snprintf(why, sizeof why, "%s", e->msg);
                    trex_err_set(e, r, "%s: replaced, but the old store could not be removed "
                                       "(it is left at %s): %s",
                                 w->final, w->tmp, why);
                }
            }
        }
    }
    if (r == 0)
        trex_txn_stop_at("done");
    trex_dir_unlock(lk);
    return r;
}

