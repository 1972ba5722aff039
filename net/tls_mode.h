// tls_mode: when a protocol connection is TLS 1.3 (net/tls.h) — shared by the server's config
// and the clients' options
#pragma once

namespace bipedlab::net {

enum class TlsMode {
  kAuto,  // TLS unless the connection is over loopback (the default)
  kOn,    // always TLS, loopback too (--tls)
  kOff,   // never (a server needs insecure to serve a non-loopback address this way)
};

}  // namespace bipedlab::net
