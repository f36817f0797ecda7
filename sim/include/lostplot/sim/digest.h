// Digests of streams and campaigns, for change-indication tests: any change
// to what the simulation writes changes the digest, which a test compares
// with a checked-in value.
//
// The digest is 64-bit FNV-1a over the exact bytes of the stream CSV
// (FormatStreamCsv), written as 16 lower-case hex digits. It is not a
// cryptographic hash; it only has to notice change.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "lostplot/base/status.h"
#include "lostplot/detector/stream.h"

namespace lostplot::sim {

// FNV-1a 64 of `bytes`, continuing from `state` (start with the default).
std::uint64_t Fnv1a64(std::string_view bytes,
                      std::uint64_t state = 14695981039346656037ULL);

// 16 lower-case hex digits.
std::string HexDigest(std::uint64_t digest);

// The digest of the stream's CSV text.
std::string StreamDigest(const VelocityStream& stream);

// The digest of a file's bytes.
Status FileDigest(const std::string& path, std::string* digest);

// The digest of a campaign folder: of DIR/index.csv, then of every stream it
// lists, in index order. Errors name the missing or unreadable file.
Status CampaignDigest(const std::string& dir, std::string* digest);

// The same digest for an index not yet written: `index` is the text that
// DIR/index.csv will hold (errors still name that path), so a campaign can
// write its index and summary together, all or nothing.
Status CampaignDigestOfIndex(const std::string& dir, const std::string& index,
                             std::string* digest);

}  // namespace lostplot::sim
