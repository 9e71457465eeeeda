#define K 0.1
#ifdef K
#if K > 0 && defined(K)
displacement d(float Km = K, float f = 2; color c = (1,0,0)) { P += Km * N . I * N ^ dPdu; }
#endif
#else
#error no
#endif
