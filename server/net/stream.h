// The two kinds of connection the station serves on its one port, plain TCP
// (loopback, or when the operator allows it) and TLS (OpenSSL through
// Beast's ssl_stream), as one stream type: see robot-link/transport.
#ifndef CANARY_SERVER_NET_STREAM_H_
#define CANARY_SERVER_NET_STREAM_H_

#include "robot-link/transport/byte_stream.h"

namespace canary::server {

using AnyStream = transport::ByteStream;

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_STREAM_H_
