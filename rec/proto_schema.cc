#include "rec/proto_schema.h"

#include <google/protobuf/descriptor.pb.h>

#include <set>

namespace bipedlab::rec {

namespace {

void add_file(const google::protobuf::FileDescriptor* f, std::set<std::string>& seen,
              google::protobuf::FileDescriptorSet& set) {
  if (!seen.insert(f->name()).second) return;
  for (int i = 0; i < f->dependency_count(); ++i) add_file(f->dependency(i), seen, set);
  f->CopyTo(set.add_file());
}

}  // namespace

std::string file_descriptor_set(const google::protobuf::Descriptor* message) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> seen;
  add_file(message->file(), seen, set);
  return set.SerializeAsString();
}

}  // namespace bipedlab::rec
