// libcerf's header pulls in C99 <complex.h>; keep its pedantic warnings out of our build.
#pragma once
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic"
#include <cerf.h>
#pragma GCC diagnostic pop
