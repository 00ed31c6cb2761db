/* The codecs of the store's files (docs/FORMAT.md): manifest text, index
 * image, brick-file header.  Internal to io/ (the store and the writer use
 * them) and to the tests that check them byte by byte. */
#ifndef TREX_FORMAT_H
#define TREX_FORMAT_H

#include "trex_io.h"

/* ---- manifest ----------------------------------------------------- */
/* Parse manifest text (not NUL-terminated; len bytes).  `name` is used in
 * messages.  On success *m owns malloc'd stripe strings. */
int trex_manifest_parse(const char *buf, size_t len, const char *name,
                        struct trex_manifest *m, struct trex_err *e);
/* Format into a malloc'd NUL-terminated string. */
int trex_manifest_format(const struct trex_manifest *m, char **out);
void trex_manifest_free(struct trex_manifest *m);

/* ---- index -------------------------------------------------------- */
#define TREX_INDEX_MAGIC "TREXIDX1"
#define TREX_INDEX_HEADER 64u
#define TREX_INDEX_RECORD 32u
#define TREX_REC_WRITTEN 1u
/* Parse an index file image: checks magic, version, counts against the
 * expectation and the trailing checksum.  recs must hold steps*bricks. */
int trex_index_parse(const void *buf, size_t len, const char *name,
                     uint32_t steps, uint32_t nbricks,
                     struct trex_brick_rec *recs, struct trex_err *e);
/* Size of the index file for the given counts (0 on overflow). */
size_t trex_index_size(uint32_t steps, uint32_t nbricks);
void trex_index_format(void *buf, uint32_t steps, uint32_t nbricks,
                       const struct trex_brick_rec *recs);

/* ---- brick file header -------------------------------------------- */
#define TREX_BRICK_MAGIC "TREXBRK1"
struct trex_brick_hdr {
    uint64_t store_id;
    uint32_t brick, steps;
    uint32_t sdims[3];
    uint32_t vbytes;
    uint64_t payload_bytes, slot_bytes;
};
void trex_brick_hdr_format(void *buf4096, const struct trex_brick_hdr *h);
int trex_brick_hdr_parse(const void *buf4096, const char *name,
                         struct trex_brick_hdr *h, struct trex_err *e);

#endif
