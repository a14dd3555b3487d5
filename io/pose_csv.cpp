#include "io/pose_csv.hpp"
