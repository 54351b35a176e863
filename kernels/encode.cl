/* Linear RGB to 8-bit sRGB on the device: the bytes of algcl/srgb.py's srgb_bytes for float32
 * values, through its tables. Value c (NaN and below 0 taken as 0, above 1 as 1) falls in bucket
 * i = floor(c * buckets), exact since buckets is a power of two; its byte is start[i], plus one where
 * c reaches the one threshold the bucket may hold (following[i]: rounded up to float32, +inf where
 * there is none). Comparisons and a scaling by a power of two only: no rounding enters. */

/* The RGB of `count` RGBA pixels (4 floats a pixel) as 3 bytes a pixel. */
__kernel void srgb_bytes(__global const float *rgba, long count, int buckets, __global const uchar *start,
                         __global const float *following, __global uchar *out)
{
    const size_t pixel = get_global_id(0);
    if (pixel >= (size_t)count) return;
    for (int c = 0; c < 3; ++c) {
        float v = rgba[4 * pixel + c];
        v = v > 0 ? v : 0; /* NaN too */
        v = v < 1 ? v : 1;
        const int i = (int)(v * (float)buckets);
        out[3 * pixel + c] = start[i] + (v >= following[i] ? 1 : 0);
    }
}
