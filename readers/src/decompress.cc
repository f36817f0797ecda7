// Decompression of log chunks: lz4 (frame format), zstd and bz2, each an
// optional build feature. Without its library a decoder returns
// Status::Unavailable naming the Debian package to install.
#include <algorithm>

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

// The output buffer to start with: the stated size when the input could
// plausibly expand to it, else a guess from the input that grows on demand,
// so that a corrupt size field cannot make the reader allocate gigabytes.
std::size_t Reserve(std::string_view in, std::uint64_t size) {
  const std::uint64_t guess = 16ull * in.size() + (64u << 10);
  std::uint64_t n = size > 0 ? std::min(size, guess) : guess;
  return static_cast<std::size_t>(std::min(n, kMaxChunkBytes));
}

// Grows `out` for more output; false when it may not grow (past the stated
// size, or past kMaxChunkBytes).
bool Grow(std::string* out, std::uint64_t size) {
  const std::uint64_t limit = size > 0 ? std::min(size, kMaxChunkBytes) : kMaxChunkBytes;
  if (out->size() >= limit) return false;
  out->resize(static_cast<std::size_t>(std::min<std::uint64_t>(2ull * out->size() + 1024, limit)));
  return true;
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
    if (produced == out->size() && !Grow(out, size)) {
      status = Status::Input(what + ": lz4 data expands past " +
                             std::to_string(out->size()) + " bytes" +
                             (size > 0 ? ", the size the chunk states" : ""));
      break;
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
    if (produced == out->size() && !Grow(out, size)) {
      status = Status::Input(what + ": zstd data expands past " +
                             std::to_string(out->size()) + " bytes" +
                             (size > 0 ? ", the size the chunk states" : ""));
      break;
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
  bz_stream stream{};
  if (BZ2_bzDecompressInit(&stream, 0, 0) != BZ_OK) {
    return Status::Input(what + ": cannot create a bz2 context");
  }
  out->assign(Reserve(in, size), '\0');
  stream.next_in = const_cast<char*>(in.data());
  stream.avail_in = static_cast<unsigned int>(std::min<std::size_t>(in.size(), 0xffffffffu));
  std::size_t produced = 0;
  Status status;
  while (true) {
    if (produced == out->size() && !Grow(out, size)) {
      status = Status::Input(what + ": bz2 data expands past the " +
                             std::to_string(size) + " bytes the chunk states");
      break;
    }
    stream.next_out = out->data() + produced;
    stream.avail_out = static_cast<unsigned int>(out->size() - produced);
    const int r = BZ2_bzDecompress(&stream);
    produced = out->size() - stream.avail_out;
    if (r == BZ_STREAM_END) break;
    if (r != BZ_OK) {
      status = Status::Input(what + ": corrupt bz2 data (bzlib error " +
                             std::to_string(r) + ")");
      break;
    }
    if (stream.avail_in == 0 && stream.avail_out > 0) {
      status = Status::Input(what + ": bz2 data ends inside the stream");
      break;
    }
  }
  BZ2_bzDecompressEnd(&stream);
  out->resize(produced);
  return status;
#else
  (void)in; (void)size; (void)out;
  return Status::Unavailable(what + ": bz2 chunks need libbz2; this lostplot "
                             "was built without it (install libbz2-dev and "
                             "rebuild)");
#endif
}

}  // namespace lostplot::readers::internal
