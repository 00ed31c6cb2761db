# io: the brick store, sources, quantization, the writer, the striped
# reader and its engines, the bricking engine.  Knows no pixels.
trex_add_library(trex_io
  SOURCES util.c quant.c geom.c format.c store.c txn.c writer.c wpool.c nrrd.c nifti.c netcdf.c hdf5.c guard.c vti.c source.c reader.c
    ring.c stripe.c slotmem.c engine.c numa.c
    backend_uring.c backend_aio.c backend_sync.c hash.c hash_avx2.c convert.c probe.c box.c
  HEADERS trex_io.h trex_quant.h trex_store.h trex_writer.h trex_reader.h trex_source.h
    trex_convert.h)
# The quantization loops are the hot path of convert; let them vectorize
# (select-by-compare needs -fno-trapping-math; trex never reads FP flags).
set_source_files_properties(quant.c PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
# Payload checksums: an AVX2 build of XXH3 beside libxxhash's baseline one,
# picked at run time (hash.c)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(hash_avx2.c PROPERTIES COMPILE_OPTIONS "-O3;-mavx2")
endif()
target_include_directories(trex_io PRIVATE ${AIO_INC} ${NUMA_INC} ${NIFTI_INC})
target_link_libraries(trex_io PUBLIC trex_common
  PRIVATE PkgConfig::XXHASH PkgConfig::URING PkgConfig::NETCDF PkgConfig::HDF5 PkgConfig::EXPAT aio numa nifti2 znz ZLIB::ZLIB Threads::Threads m)
