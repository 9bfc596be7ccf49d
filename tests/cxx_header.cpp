// The public header must compile as C++ (and link against the C library).
#include "ctd.h"
#include <cstdio>
#include <cstring>

int main()
{
    ctd_file *f = ctd_file_new();
    const char *msg = ctd_strerror(CTD_E_CRC);
    int ok = f != nullptr && std::strcmp(ctd_version(), CTD_VERSION_STRING) == 0 &&
             std::strcmp(msg, "CRC-32 mismatch") == 0;
    ctd_file_free(f);
    std::printf("cxx_header: %s\n", ok ? "ok" : "FAILED");
    return ok ? 0 : 1;
}
