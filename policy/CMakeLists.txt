# fmea::policy — LibTorch MAPPO with the FMEA safety context. The only layer (with experiments)
# that links LibTorch.
fmea_library(policy
  SOURCES
    src/config.cpp
    src/data_parallel.cpp
    src/distributed.cpp
    src/networks.cpp
    src/ppo.cpp
    src/semantics_state.cpp
    src/trainer.cpp
    src/evaluate.cpp
    src/trust_region.cpp
  EXPORT fmeanetPolicyTargets
  PUBLIC_DEPS fmea::semantics fmea::env ${TORCH_LIBRARIES}
  PRIVATE_DEPS fmea::solvers)
install(EXPORT fmeanetPolicyTargets NAMESPACE fmea:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmeanet)
# torch/torch.h costs 15-23 s per translation unit: compile it once.
target_precompile_headers(fmea_policy PRIVATE <torch/torch.h>)
