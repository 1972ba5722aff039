// tls: TLS 1.3 with an external pre-shared key (RFC 8446 §2.2, "external PSK") derived from
// the shared key file, for the protocol's non-loopback connections (docs/protocol.md,
// "Transport security"). No certificates: whoever holds the key file can connect, exactly as
// with the HMAC handshake, and the (EC)DHE exchange (psk_dhe_ke) gives forward secrecy.
#pragma once

#include <boost/asio/ssl/context.hpp>
#include <string>

#include "net/tls_mode.h"

namespace bipedlab::net {

// the identity a client announces (the server accepts any: the key is the secret)
constexpr const char* kTlsIdentity = "bipedlab";
// the label of the PSK's derivation
constexpr const char* kTlsPskLabel = "bipedlab-tls13-psk-v1";

// the TLS 1.3 external PSK of a shared key: HMAC-SHA256(key, "bipedlab-tls13-psk-v1"), so the
// HMAC handshake's key is never used as a TLS key itself (32 bytes)
std::string tls_psk(const std::string& key);

// a TLS 1.3-only context keyed by tls_psk(key), SHA-256 cipher suites only (the PSK's hash),
// no session tickets; server: no certificate, any identity; client: identity kTlsIdentity
boost::asio::ssl::context make_tls_context(const std::string& key, bool server);

// whether `host` is a loopback address (127.0.0.0/8, ::1, ::ffff:127.x); names are not
bool is_loopback(const std::string& host);

}  // namespace bipedlab::net
