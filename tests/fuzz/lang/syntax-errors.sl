displacement d() {
  float a = ;
  P = P + * 2;
  if (a { N = ; }
  x = "unterminated
  /* never closed
