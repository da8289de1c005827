fmea_test(policy_tests WHOLE
  SOURCES config_test.cpp ppo_test.cpp networks_test.cpp trust_region_test.cpp trainer_test.cpp
  LIBS fmea::policy)
target_precompile_headers(policy_tests PRIVATE <torch/torch.h>)
