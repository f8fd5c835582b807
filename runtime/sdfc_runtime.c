#include "sdfc_abi.h"
int sdfc_abi_version(void) { return SDFC_ABI_VERSION; }
