// proto_schema: a protobuf message type's schema as MCAP's "protobuf" schema encoding wants it:
// the serialized FileDescriptorSet of its .proto file and every file that one imports
#pragma once

#include <google/protobuf/descriptor.h>

#include <string>

namespace bipedlab::rec {

// the files in dependency order (imports first), each once
std::string file_descriptor_set(const google::protobuf::Descriptor* message);

}  // namespace bipedlab::rec
