// Placeholder: replaced by the stability cases.
#pragma once
