/* The libsurvive .rec reader: the pcap harness with a .rec seed corpus (the
 * backend is chosen by content, so the name only documents intent). */
#define FUZZ_CAPTURE_NAME "input.rec"
#include "fuzz_pcap.c"
