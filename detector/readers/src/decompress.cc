// Decompression of log chunks: lz4 (frame format), zstd and bz2, each an
// optional build feature. Without its library a decoder returns
// Status::Unavailable naming the Debian package to install.
#include "internal.h"

#ifdef LOSTPLOT_HAVE_LZ4
#include <lz4frame.h>
#endif
#ifdef LOSTPLOT_HAVE_ZSTD
#include <zstd.h>
#endif
#ifdef LOSTPLOT_HAVE_BZ2
#include <bzlib.h>
#endif

namespace lostplot::readers::internal {
namespace {

// The output size to reserve: the stated size if given, else a bounded guess.
std::size_t Reserve(std::string_view in, std::uint64_t size) {
  if (size > 0 && size <= kMaxChunkBytes) return static_cast<std::size_t>(size);
  const std::uint64_t guess = 4ull * in.size() + 1024;
  return static_cast<std::size_t>(guess < kMaxChunkBytes ? guess : kMaxChunkBytes);
}

}  // namespace

Status DecompressLz4Frame(std::string_view in, std::uint64_t size,
                          const std::string& what, std::string* out) {
#ifdef LOSTPLOT_HAVE_LZ4
  LZ4F_dctx* ctx = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) {
    return Status::Input(what + ": cannot create an lz4 context");
  }
  out->assign(Reserve(in, size), '\0');
  std::size_t produced = 0, consumed = 0;
  Status status;
  while (true) {
    if (produced == out->size()) {
      if (out->size() >= kMaxChunkBytes) {
        status = Status::Input(what + ": lz4 data expands past " +
                               std::to_string(kMaxChunkBytes) + " bytes");
        break;
      }
      out->resize(std::min<std::size_t>(out->size() * 2 + 1024, kMaxChunkBytes));
    }
    std::size_t dst = out->size() - produced;
    std::size_t src = in.size() - consumed;
    const std::size_t r = LZ4F_decompress(ctx, out->data() + produced, &dst,
                                          in.data() + consumed, &src, nullptr);
    if (LZ4F_isError(r)) {
      status = Status::Input(what + ": corrupt lz4 data near byte " +
                             std::to_string(consumed) + " of the chunk: " +
                             LZ4F_getErrorName(r));
      break;
    }
    produced += dst;
    consumed += src;
    if (r == 0) break;  // Frame complete.
    if (consumed >= in.size() && dst == 0) {
      status = Status::Input(what + ": lz4 data ends inside a frame (" +
                             std::to_string(in.size()) + " bytes read)");
      break;
    }
  }
  LZ4F_freeDecompressionContext(ctx);
  out->resize(produced);
  if (status.ok() && size > 0 && produced != size) {
    return Status::Input(what + ": lz4 data gave " + std::to_string(produced) +
                         " bytes; expected " + std::to_string(size));
  }
  return status;
#else
  (void)in; (void)size; (void)out;
  return Status::Unavailable(what + ": lz4 chunks need liblz4; this lostplot "
                             "was built without it (install liblz4-dev and "
                             "rebuild)");
#endif
}

Status DecompressZstd(std::string_view in, std::uint64_t size,
                      const std::string& what, std::string* out) {
#ifdef LOSTPLOT_HAVE_ZSTD
  ZSTD_DCtx* ctx = ZSTD_createDCtx();
  if (ctx == nullptr) return Status::Input(what + ": cannot create a zstd context");
  out->assign(Reserve(in, size), '\0');
  ZSTD_inBuffer input{in.data(), in.size(), 0};
  std::size_t produced = 0;
  Status status;
  std::size_t r = 1;
  while (true) {
    if (produced == out->size()) {
      if (out->size() >= kMaxChunkBytes) {
        status = Status::Input(what + ": zstd data expands past " +
                               std::to_string(kMaxChunkBytes) + " bytes");
        break;
      }
      out->resize(std::min<std::size_t>(out->size() * 2 + 1024, kMaxChunkBytes));
    }
    ZSTD_outBuffer output{out->data(), out->size(), produced};
    r = ZSTD_decompressStream(ctx, &output, &input);
    produced = output.pos;
    if (ZSTD_isError(r)) {
      status = Status::Input(what + ": corrupt zstd data near byte " +
                             std::to_string(input.pos) + " of the chunk: " +
                             ZSTD_getErrorName(r));
      break;
    }
    if (r == 0 && input.pos == input.size) break;
    if (input.pos == input.size && output.pos < output.size) {
      status = Status::Input(what + ": zstd data ends inside a frame");
      break;
    }
  }
  ZSTD_freeDCtx(ctx);
  out->resize(produced);
  if (status.ok() && size > 0 && produced != size) {
    return Status::Input(what + ": zstd data gave " + std::to_string(produced) +
                         " bytes; expected " + std::to_string(size));
  }
  return status;
#else
  (void)in; (void)size; (void)out;
  return Status::Unavailable(what + ": zstd chunks need libzstd; this lostplot "
                             "was built without it (install libzstd-dev and "
                             "rebuild)");
#endif
}

Status DecompressBz2(std::string_view in, std::uint64_t size,
                     const std::string& what, std::string* out) {
#ifdef LOSTPLOT_HAVE_BZ2
  if (size == 0 || size > kMaxChunkBytes) {
    return Status::Input(what + ": bz2 chunk size " + std::to_string(size) +
                         " out of range 1.." + std::to_string(kMaxChunkBytes));
  }
  out->assign(static_cast<std::size_t>(size), '\0');
  unsigned int length = static_cast<unsigned int>(size);
  const int r = BZ2_bzBuffToBuffDecompress(
      out->data(), &length, const_cast<char*>(in.data()),
      static_cast<unsigned int>(in.size()), 0, 0);
  if (r != BZ_OK) {
    return Status::Input(what + ": corrupt bz2 data (bzlib error " +
                         std::to_string(r) + ")");
  }
  out->resize(length);
  return Status::Ok();
#else
  (void)in; (void)size; (void)out;
  return Status::Unavailable(what + ": bz2 chunks need libbz2; this lostplot "
                             "was built without it (install libbz2-dev and "
                             "rebuild)");
#endif
}

}  // namespace lostplot::readers::internal
