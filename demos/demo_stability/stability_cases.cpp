// Placeholder: replaced by the stability cases.
#include "stability_cases.h"
