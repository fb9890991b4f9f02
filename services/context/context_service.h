// ambulo.v1.ContextService: a stateless translator between the v1 API and motion/.
#pragma once

#include "ambulo/v1/context.grpc.pb.h"

namespace ambulo::services::context {

class ContextServiceImpl final : public ambulo::v1::ContextService::Service {
 public:
  ContextServiceImpl() = default;
};

}  // namespace ambulo::services::context
