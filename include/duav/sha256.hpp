#pragma once
// SHA-256 (FIPS 180-4) of a byte string, as lowercase hex: the provenance of a sweep (the sweep
// file's hash, comparable with `sha256sum FILE`, and the fingerprint of its whole plan).

#include <string>
#include <string_view>

namespace duav {

std::string sha256_hex(std::string_view bytes);

}  // namespace duav
