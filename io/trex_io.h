/* trex io: the brick store (manifest, index, brick files), value
 * quantization, sources (raw, NRRD, functions), store writing, the
 * streaming reader and the bricking engine.  An umbrella over one header
 * each:
 *   trex_quant.h    value types, the quantization map, range scans
 *   trex_store.h    geometry, manifest, index records, the store (read side)
 *   trex_writer.h   writing a store
 *   trex_reader.h   the striped streaming reader
 *   trex_source.h   the input of a conversion
 *   trex_convert.h  bricking a source into a store (the engine of convert, gen)
 *
 * Conventions: functions return 0 (or a count) on success and a negative
 * errno on failure.  Functions that can fail for a reason worth naming take
 * a `struct trex_err` and fill it with a one-line message that names the
 * file and the problem; the library never prints and never exits. */
#ifndef TREX_IO_H
#define TREX_IO_H

#include "trex_common.h" /* the error type, the clock, input files */
#include "trex_quant.h"
#include "trex_store.h"
#include "trex_writer.h"
#include "trex_reader.h"
#include "trex_source.h"
#include "trex_convert.h"

#endif
