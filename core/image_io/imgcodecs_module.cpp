// The imgcodecs module (lib/beeloop/libbeeloop_imgcodecs.so): cv::imread for
// the formats beeloop does not decode itself, in a library that is loaded only
// when such a file is read (image_io.hpp says why).
#include <opencv2/imgcodecs.hpp>

extern "C" __attribute__((visibility("default"))) bool beeloop_imgcodecs_read(const char* path,
                                                                              int flags,
                                                                              cv::Mat* out) {
  try {
    *out = cv::imread(path, flags);
    return true;
  } catch (...) {  // nothing may cross back into the caller but the result
    return false;
  }
}
