# env tests
