/* The smallest libFuzzer target: tests/runtime/test_fuzz_step.py links it to see that clang's fuzzer runtime is there. */
#include <stdint.h>
#include <stddef.h>
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { (void)d; (void)n; return 0; }
