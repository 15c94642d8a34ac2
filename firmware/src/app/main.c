/* wmr-controller: placeholder until the loop lands (H4). */
int main(void)
{
    return 0;
}
