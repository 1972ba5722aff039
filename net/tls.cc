#include "net/tls.h"

#include <openssl/ssl.h>

#include <boost/asio/ip/address.hpp>
#include <cstring>
#include <stdexcept>

#include "net/auth.h"

namespace bipedlab::net {

namespace ssl = boost::asio::ssl;

namespace {
// TLS_AES_128_GCM_SHA256, the suite the PSK is bound to (RFC 8446 §4.2.11: a PSK has one hash)
const unsigned char kPskSuite[2] = {0x13, 0x01};

// the PSK lives as long as its context: freed with it
void free_psk(void*, void* ptr, CRYPTO_EX_DATA*, int, long, void*) {
  delete static_cast<std::string*>(ptr);
}
int psk_index() {
  static const int index = SSL_CTX_get_ex_new_index(0, nullptr, nullptr, nullptr, free_psk);
  return index;
}
// the PSK of a connection's context, as a TLS 1.3 session to resume
SSL_SESSION* psk_session(SSL* ssl) {
  const auto* psk =
      static_cast<const std::string*>(SSL_CTX_get_ex_data(SSL_get_SSL_CTX(ssl), psk_index()));
  const SSL_CIPHER* suite = SSL_CIPHER_find(ssl, kPskSuite);
  SSL_SESSION* s = SSL_SESSION_new();
  if (!psk || !suite || !s ||
      !SSL_SESSION_set1_master_key(s, reinterpret_cast<const unsigned char*>(psk->data()),
                                   psk->size()) ||
      !SSL_SESSION_set_cipher(s, suite) || !SSL_SESSION_set_protocol_version(s, TLS1_3_VERSION)) {
    SSL_SESSION_free(s);
    return nullptr;
  }
  return s;
}

// server: every identity gets the one PSK (a wrong key fails the binder, RFC 8446 §4.2.11.2)
int find_session(SSL* ssl, const unsigned char*, size_t, SSL_SESSION** sess) {
  *sess = psk_session(ssl);
  return *sess ? 1 : 0;
}

// client: offer the PSK (md: the hash a HelloRetryRequest fixed, if any)
int use_session(SSL* ssl, const EVP_MD* md, const unsigned char** id, size_t* idlen,
                SSL_SESSION** sess) {
  SSL_SESSION* s = psk_session(ssl);
  if (!s) return 0;
  if (md && md != SSL_CIPHER_get_handshake_digest(SSL_SESSION_get0_cipher(s))) {
    SSL_SESSION_free(s);
    *sess = nullptr;
    return 1;
  }
  *id = reinterpret_cast<const unsigned char*>(kTlsIdentity);
  *idlen = std::strlen(kTlsIdentity);
  *sess = s;
  return 1;
}

}  // namespace

std::string tls_psk(const std::string& key) { return hmac_sha256(key, kTlsPskLabel); }

ssl::context make_tls_context(const std::string& key, bool server) {
  ssl::context ctx(server ? ssl::context::tls_server : ssl::context::tls_client);
  SSL_CTX* c = ctx.native_handle();
  if (!SSL_CTX_set_min_proto_version(c, TLS1_3_VERSION) ||
      !SSL_CTX_set_ciphersuites(c, "TLS_AES_128_GCM_SHA256:TLS_CHACHA20_POLY1305_SHA256"))
    throw std::runtime_error("TLS: OpenSSL refused the TLS 1.3 settings");
  SSL_CTX_set_num_tickets(c, 0);
  SSL_CTX_set_options(c, SSL_OP_NO_TICKET);
  // the PSK in the context's own ex data slot (Asio keeps its verify callback in app data)
  SSL_CTX_set_ex_data(c, psk_index(), new std::string(tls_psk(key)));
  if (server) {
    SSL_CTX_set_psk_find_session_callback(c, find_session);
  } else {
    SSL_CTX_set_psk_use_session_callback(c, use_session);
  }
  return ctx;
}

bool is_loopback(const std::string& host) {
  boost::system::error_code ec;
  auto a = boost::asio::ip::make_address(host, ec);
  if (ec) return false;
  if (a.is_v6() && a.to_v6().is_v4_mapped())
    return boost::asio::ip::make_address_v4(boost::asio::ip::v4_mapped, a.to_v6()).is_loopback();
  return a.is_loopback();
}

}  // namespace bipedlab::net
