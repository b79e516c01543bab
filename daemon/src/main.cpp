#include <cstdio>
int main() { std::puts("rheovaned: under construction"); return 1; }
