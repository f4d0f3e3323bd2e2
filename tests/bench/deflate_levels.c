// SPDX-License-Identifier: GPL-3.0-or-later
// One-off comparison of deflate libraries behind docs/methods.md 2 (compression): zlib 1/2/6, libdeflate 1-6, ISA-L 0-3
// on the raw payload of a NRRD file (one thread): ratio, compress and inflate MB/s. Not built by CMake (libdeflate is
// not a dependency):  cc -O2 tests/bench/deflate_levels.c -o /tmp/deflate_levels -lz -ldeflate -lisal && /tmp/deflate_levels OUT.nrrd
// The inputs measured: resample-iso outputs of tests/data/ct_head_promed0051.nrrd at --spacing 0.7 (float, --type int16)
// and of R5 (tests/bench/resample_bench.py).
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <zlib.h>
#include <libdeflate.h>
#include <isa-l/igzip_lib.h>
static double now(){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec+t.tv_nsec*1e-9;}
static unsigned char* payload(const char* p,size_t*n){FILE*f=fopen(p,"rb");fseek(f,0,SEEK_END);long s=ftell(f);fseek(f,0,SEEK_SET);unsigned char*b=malloc(s);fread(b,1,s,f);fclose(f);
 unsigned char*h=(unsigned char*)strstr((char*)b,"\n\n");size_t off=h-b+2;*n=s-off;unsigned char*o=malloc(*n);memcpy(o,b+off,*n);free(b);return o;}
int main(int c,char**v){size_t n;unsigned char*in=payload(v[1],&n);size_t cap=n+n/10+(1<<16);unsigned char*out=malloc(cap);unsigned char*back=malloc(n);
 printf("%s: %zu bytes\n",v[1],n);
 int zl[]={1,2,6};for(int i=0;i<3;i++){z_stream s;memset(&s,0,sizeof s);deflateInit2(&s,zl[i],Z_DEFLATED,-15,8,Z_DEFAULT_STRATEGY);s.next_in=in;s.avail_in=n;s.next_out=out;s.avail_out=cap;double t=now();deflate(&s,Z_FINISH);t=now()-t;size_t m=s.total_out;deflateEnd(&s);
  z_stream d;memset(&d,0,sizeof d);inflateInit2(&d,-15);d.next_in=out;d.avail_in=m;d.next_out=back;d.avail_out=n;double u=now();inflate(&d,Z_FINISH);u=now()-u;inflateEnd(&d);
  printf("zlib %d: ratio %.3f comp %.0f MB/s inflate %.0f MB/s ok=%d\n",zl[i],(double)m/n,n/t/1e6,n/u/1e6,!memcmp(in,back,n));}
 int ll[]={1,2,3,4,6};for(int i=0;i<5;i++){struct libdeflate_compressor*co=libdeflate_alloc_compressor(ll[i]);double t=now();size_t m=libdeflate_deflate_compress(co,in,n,out,cap);t=now()-t;libdeflate_free_compressor(co);
  struct libdeflate_decompressor*de=libdeflate_alloc_decompressor();double u=now();size_t got;libdeflate_deflate_decompress(de,out,m,back,n,&got);u=now()-u;libdeflate_free_decompressor(de);
  printf("libdeflate %d: ratio %.3f comp %.0f MB/s inflate %.0f MB/s ok=%d\n",ll[i],(double)m/n,n/t/1e6,n/u/1e6,!memcmp(in,back,n));}
 int il[]={0,1,2,3};for(int i=0;i<4;i++){struct isal_zstream s;isal_deflate_init(&s);s.level=il[i];size_t lb[]={0,ISAL_DEF_LVL1_DEFAULT,ISAL_DEF_LVL2_DEFAULT,ISAL_DEF_LVL3_DEFAULT};unsigned char*lbuf=malloc(lb[i]+1);s.level_buf=il[i]?lbuf:NULL;s.level_buf_size=lb[i];
  s.next_in=in;s.avail_in=n;s.next_out=out;s.avail_out=cap;s.end_of_stream=1;s.flush=NO_FLUSH;double t=now();int r=isal_deflate(&s);t=now()-t;size_t m=s.total_out;
  struct inflate_state st;isal_inflate_init(&st);st.next_in=out;st.avail_in=m;st.next_out=back;st.avail_out=n;double u=now();int r2=isal_inflate(&st);u=now()-u;
  printf("isal %d: ratio %.3f comp %.0f MB/s inflate %.0f MB/s ok=%d r=%d %d\n",il[i],(double)m/n,n/t/1e6,n/u/1e6,!memcmp(in,back,n),r,r2);free(lbuf);}
}
