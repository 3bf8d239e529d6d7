// SHA-256 of a byte string as 64 lower-case hex digits (OpenSSL's EVP
// digest): the model and suite fingerprints of RESULT.json and report.json.
#pragma once

#include <string>
#include <string_view>

namespace calica {

std::string Sha256Hex(std::string_view bytes);

}  // namespace calica
